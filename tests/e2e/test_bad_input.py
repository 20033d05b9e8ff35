"""Bad input exits 2 with one line naming the problem, before any work starts."""

from __future__ import annotations

import pytest
from typer.testing import CliRunner

from navguard.cli import app

runner = CliRunner()

GRID = '[[grid]]\nworlds = ["free"]\nattacks = ["omi"]\nrates = [0.5]\ndefences = ["none"]\nmax_steps = [2]\n'


def _spec(tmp_path, text: str, name="s.toml"):
    p = tmp_path / name
    p.write_text(text)
    return str(p)


SPECS = {
    "rate above 1": (GRID.replace("[0.5]", "[1.5]"), "rates"),
    "negative rate": (GRID.replace("[0.5]", "[-0.1]"), "rates"),
    "nan rate": (GRID.replace("[0.5]", "[nan]"), "rates"),
    "threat rate 2": ('[[grid]]\nthreats = [["omi", 2.0]]\n', "threats"),
    "zero steps": (GRID.replace("max_steps = [2]", "max_steps = [0]"), "max_steps"),
    "negative tau": (GRID + "timeout_s = [-1]\n", "timeout_s"),
    "morse encoding": ('encoding = "morse"\n' + GRID, "encoding"),
    "a billion trials": ("trials = 1000000000\n" + GRID, "trials"),
    "a huge grid": (GRID.replace("[0.5]", "[" + ", ".join(f"{i / 200000:.6f}" for i in range(200_000)) + "]"),
                    "split the sweep"),
    "empty grid list": ("grid = []\n", "grid"),
    "no worlds": (GRID.replace('["free"]', "[]"), "worlds"),
    "unknown brain": (GRID + 'brains = ["telepathy:x"]\n', "telepathy"),
    "empty defence": (GRID.replace('["none"]', '[""]'), "defence"),
}


@pytest.mark.parametrize("case", sorted(SPECS))
def test_bad_sweep_spec(tmp_path, case):
    text, needle = SPECS[case]
    res = runner.invoke(app, ["sweep", _spec(tmp_path, text), "--db", f"sqlite:///{tmp_path}/x.db"])
    assert res.exit_code == 2, (case, res.output, repr(res.exception))
    assert res.stderr.startswith("error: ") and res.stderr.count("\n") == 1 and needle in res.stderr, res.stderr
    assert not (tmp_path / "x.db").exists()  # rejected before the store was even opened


def test_binary_spec_file(tmp_path):
    p = tmp_path / "bin.toml"
    p.write_bytes(bytes(range(256)) * 4)
    res = runner.invoke(app, ["sweep", str(p)])
    assert res.exit_code == 2 and "cannot be read as TOML text" in res.stderr


@pytest.mark.parametrize("args,needle", [
    (["run", "--seed", "-1"], "--seed"),
    (["run", "--seed", str(2**70)], "--seed"),
    (["run", "--defence", ""], "--defence is empty"),
    (["sweep", "--preset", "scenario2", "--rule", "nope"], "--rule"),
    (["report", "--rule", "nope"], "--rule"),
    (["bench", "--n", "0"], "--n"),
    (["demo", "--seeds", "0"], "--seeds"),
    (["sweep", "--preset", "scenario2", "--workers", "-1"], "--workers"),
    (["sweep", "--preset", "scenario2", "--concurrency", "0"], "--concurrency"),
    (["sweep", "--preset", "scenario2", "--trials", "-1"], "--trials"),
    (["run", "--db", "postgresql+psycopg://u:hunter2@127.0.0.1:1/none"], "cannot open the store"),
])
def test_bad_cli_values(tmp_path, args, needle):
    if "--db" not in args:
        args = args + ["--db", f"sqlite:///{tmp_path}/x.db"] if args[0] in ("run", "sweep", "report") else args
    res = runner.invoke(app, args)
    assert res.exit_code == 2, (args, res.output, repr(res.exception))
    assert res.stderr.count("\n") == 1 and needle in res.stderr, res.stderr
    assert "hunter2" not in res.stderr


@pytest.mark.parametrize("command", [["run", "--max-steps", "1"], ["report"]])
def test_garbage_sqlite_file(tmp_path, command):
    bad = tmp_path / "bad.db"
    bad.write_bytes(b"this is not a database" * 100)
    res = runner.invoke(app, command + ["--db", f"sqlite:///{bad}"])
    assert res.exit_code == 2 and "cannot open the store" in res.stderr, res.output
