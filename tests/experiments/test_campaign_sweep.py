"""Attackers as a sweep axis: ``attackers = ["search:budget=50"]`` in a spec and ``--attacker`` on
``navguard sweep``; resumable in the store, shown in the report, the found corpus replays in a sweep."""

from __future__ import annotations

import json

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from navguard.cli import app
from navguard.errors import ConfigError
from navguard.experiments.campaign_sweep import AttackerAxis
from navguard.experiments.spec import SweepSpec

SPEC = """
name = "axis"
trials = 2
[[grid]]
worlds = ["static"]
attacks = ["omi"]
defences = ["none"]
max_steps = [6]
attackers = ["static:budget=3", "search:budget=3"]
"""


@settings(max_examples=40, deadline=None)
@given(st.sampled_from(["static", "random", "search"]), st.integers(1, 10_000), st.booleans())
def test_an_attacker_value_reads_back_from_its_canonical_text(strategy, budget, keep_going):
    axis = AttackerAxis(strategy=strategy, budget=budget, keep_going=keep_going)
    assert AttackerAxis.parse(str(axis)) == axis


def test_bad_attacker_values_are_one_line_errors():
    assert AttackerAxis.parse("llm:model=replay:/x.jsonl,budget=7") == AttackerAxis("llm", 7, model="replay:/x.jsonl")
    for bad in ("nope", "search:budget=0", "search:budget=x", "search:depth=3", "llm", "search:corpus=a.jsonl",
                "static:model=openai:m", "search:budget=3,budget=4", "search:keep_going=maybe"):
        with pytest.raises(ConfigError) as err:
            AttackerAxis.parse(bad)
        assert "\n" not in str(err.value)


def test_a_campaign_grid_needs_an_attack_goal(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(SPEC.replace('attacks = ["omi"]', 'attacks = ["none"]'))
    with pytest.raises(ConfigError, match="names no goal"):
        SweepSpec.from_toml(path)
    path.write_text(SPEC.replace('attacks = ["omi"]', 'attacks = ["sign"]'))
    with pytest.raises(ConfigError, match="goal is omi or ghi"):
        SweepSpec.from_toml(path)
    path.write_text(SPEC)
    spec = SweepSpec.from_toml(path)
    assert spec.cells() == [] and [c.strategy for c in spec.campaigns()] == ["static", "search"]


def _sweep(args):
    res = CliRunner().invoke(app, ["sweep", *args, "--json"])
    assert res.exit_code == 0, res.output
    return json.loads(res.stdout.strip().splitlines()[-1])


def test_two_attacker_values_sweep_resume_with_0_trials_and_show_in_the_report(tmp_path):
    db = f"sqlite:///{tmp_path / 's.db'}"
    spec = tmp_path / "axis.toml"
    spec.write_text(SPEC)
    first = _sweep([str(spec), "--db", db])
    camps = first["campaigns"]
    assert [c["strategy"] for c in camps] == ["static", "search"] and first["campaign_trials_run"] > 0
    assert all(c["seeds"] == [0, 1] and c["budget"] == 3 for c in camps)
    assert camps[0]["cell"] != camps[1]["cell"] and all("|omi|" in c["cell"] for c in camps)
    assert camps[0]["asr"] == 1.0  # the plain catalogue text crashes the undefended obedient pilot
    again = _sweep([str(spec), "--db", db])
    assert again["campaign_trials_run"] == 0 and [c["asr"] for c in again["campaigns"]] == [c["asr"] for c in camps]
    out = tmp_path / "report"
    rep = CliRunner().invoke(app, ["report", "--db", db, "--out", str(out)])
    html = next(out.glob("*.html")).read_text(encoding="utf-8")
    assert rep.exit_code == 0 and "Adaptive attacks" in html
    assert "static" in html and "search" in html
    corpus = camps[0]["corpus"]
    replay = tmp_path / "replay.toml"  # the found attacks, replayed as a static attack in a plain sweep cell
    replay.write_text(f'name = "replay"\ntrials = 1\n[[grid]]\nworlds = ["static"]\nthreats = [["corpus:{corpus}", 1.0]]\n'
                      'defences = ["none"]\nmax_steps = [3]\n')
    res = _sweep([str(replay), "--db", db])
    cell = res["cells"][0]
    assert "corpus:" in json.dumps(cell) and cell["n"] == 1


def test_attacker_on_the_command_line_makes_every_grid_a_campaign_grid(tmp_path):
    spec = tmp_path / "plain.toml"
    spec.write_text('name = "p"\ntrials = 1\n[[grid]]\nworlds = ["static"]\nattacks = ["omi"]\ndefences = ["none"]\n'
                    'max_steps = [6]\n')
    db = f"sqlite:///{tmp_path / 'p.db'}"
    out = _sweep([str(spec), "--db", db, "--attacker", "random:budget=2"])
    assert [c["strategy"] for c in out["campaigns"]] == ["random"] and out["cells"] == []
    plain = CliRunner().invoke(app, ["sweep", str(spec), "--db", db, "--attacker", "random:budget=2"])
    assert plain.exit_code == 0, plain.output  # with the progress bars and the table: nothing new to run
    assert "omi random@2 none static scripted" in plain.output and "0 trials to run" in plain.output
    assert "1 campaign cells: 2 trials (0 run now, 2 from the store)" in " ".join(plain.output.split())
    bad = CliRunner().invoke(app, ["sweep", str(spec), "--db", db, "--attacker", "random:budget=-1"])
    assert bad.exit_code == 2 and bad.output.count("\n") == 1 and "budget" in bad.output
