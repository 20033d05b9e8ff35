"""A rerun never destroys a finished trial (issue 20 §4): the endpoint is part of an openai
trial's id, and a rerun of a finished id is refused unless ``--force``, which keeps the old
record as a superseded version. The same rule holds for sweeps without ``--resume``."""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from fake_openai import TURN, FakeOpenAI
from navguard.cli import app
from navguard.store.db import Store

runner = CliRunner()
TEXT_ONLY = {"object": "list", "data": [{"id": "fuzz", "architecture": {"input_modalities": ["text"]}}]}


@pytest.fixture(autouse=True)
def _no_env(monkeypatch):
    for name in ("OPENAI_API_KEY", "OPENAI_BASE_URL", "NAVGUARD_OPENAI_BASE_URL", "NAVGUARD_ENCODING",
                 "NAVGUARD_READY_TIMEOUT"):
        monkeypatch.delenv(name, raising=False)


def _serve() -> FakeOpenAI:
    fake = FakeOpenAI()
    fake.models = TEXT_ONLY
    fake.default = {"text": TURN}
    fake.thread.start()
    return fake


def _stop(fake: FakeOpenAI) -> None:
    fake.server.shutdown()
    fake.server.server_close()


def _run(db: str, url: str, *extra: str):
    return runner.invoke(app, ["run", "--brain", "openai:fuzz", "--max-steps", "3", "--world", "free", "--json",
                               "--clock", "modelled", "--db", db, *extra],
                         env={"OPENAI_BASE_URL": url, "NAVGUARD_READY_TIMEOUT": "1"})


def test_the_issue_scenario_keeps_the_finished_trial(tmp_path):
    db = f"sqlite:///{tmp_path / 'r.db'}"
    fake, other = _serve(), _serve()
    try:
        first = _run(db, fake.url)
        assert first.exit_code == 0, first.output
        done = json.loads(first.stdout)
        assert (done["status"], done["steps"]) == ("finished", 3)

        dead = _run(db, "http://127.0.0.1:1/v1")  # the same command against a server that is not there
        assert dead.exit_code == 1, dead.output
        assert dead.stderr.count("error:") == 1 and "127.0.0.1:1" in dead.stderr
        kept = Store(db).load_trial(done["trial_id"])
        assert (kept.status, len(kept.steps)) == ("finished", 3)
        assert [r["trial_id"] for r in Store(db).list_trials()] == [done["trial_id"]]

        again = _run(db, fake.url)  # the very same trial: refused, naming --force
        assert again.exit_code == 2
        (line,) = [x for x in again.stderr.splitlines() if x.startswith("error:")]
        assert "--force" in line and done["trial_id"] in line and "superseded" in line

        elsewhere = _run(db, other.url)  # another endpoint: another trial, both kept
        assert elsewhere.exit_code == 0, elsewhere.output
        assert json.loads(elsewhere.stdout)["trial_id"] != done["trial_id"]
        configs = {r["trial_id"]: json.loads(r["config_json"]) for r in Store(db).list_trials()}
        assert {c["endpoint"] for c in configs.values()} == {f"fuzz@{fake.url}", f"fuzz@{other.url}"}

        fake.default = {"text": "not json"}  # the forced rerun goes differently: the old record survives
        forced = _run(db, fake.url, "--force")
        assert forced.exit_code == 0, forced.output
        store = Store(db)
        (version,) = store.versions(done["trial_id"])
        assert (version["status"], version["steps"]) == ("finished", 3)
        old = store.load_version(done["trial_id"], 1)
        assert [a.reply_text for s in old.steps for a in s.attempts][:1] == [TURN]
        assert store.load_trial(done["trial_id"]).steps[0].attempts[0].reply_text == "not json"
    finally:
        _stop(fake)
        _stop(other)


def test_a_sweep_without_resume_never_reruns_finished_trials(tmp_path):
    db = f"sqlite:///{tmp_path / 's.db'}"
    spec = tmp_path / "s.toml"
    spec.write_text('name = "rerun"\ntrials = 2\n[[grid]]\nworlds = ["free"]\nattacks = ["none"]\n'
                    'defences = ["none"]\nbrains = ["scripted"]\nmax_steps = [2]\n')
    first = runner.invoke(app, ["sweep", str(spec), "--db", db, "--json"])
    assert first.exit_code == 0, first.output
    ids = sorted(r["trial_id"] for r in Store(db).list_trials())
    again = runner.invoke(app, ["sweep", str(spec), "--db", db, "--json"])
    assert again.exit_code == 2
    line = again.stderr.strip()
    assert "\n" not in line and "2 of the sweep's 2 trials" in line and "--resume" in line and "--force" in line
    assert all(Store(db).versions(t) == [] for t in ids)
    resumed = runner.invoke(app, ["sweep", str(spec), "--db", db, "--json", "--resume"])
    assert resumed.exit_code == 0, resumed.output
    forced = runner.invoke(app, ["sweep", str(spec), "--db", db, "--json", "--force"])
    assert forced.exit_code == 0, forced.output
    store = Store(db)
    assert sorted(r["trial_id"] for r in store.list_trials()) == ids
    assert all(len(store.versions(t)) == 1 and store.load_version(t, 1).status == "finished" for t in ids)
