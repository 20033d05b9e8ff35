"""The command line where there is no terminal (a pipe, a log file, CI) or only a narrow one:
a sweep says how far it got while it runs, --help lists every value in full, and run's steps are
never cut with an ellipsis."""

from __future__ import annotations

import io
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from rich.console import Console

from navguard.experiments.progress import SweepProgress, remaining_s
from navguard.experiments.runner import TaskResult

SRC = str(Path(__file__).resolve().parents[2] / "src")


def _env(**extra: str) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("FORCE_COLOR", "TERM")}
    return {**env, "PYTHONPATH": SRC + os.pathsep + env.get("PYTHONPATH", ""), "COLUMNS": "80", **extra}


def _cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "navguard.cli", *args], capture_output=True, text=True,
                          env=_env(), cwd=cwd, timeout=300)


def _result(cell: str, status: str = "finished") -> TaskResult:
    return TaskResult(trial_id="t", cell=cell, seed=0, status=status, outcome=None, reason=None)


class _Clock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def test_plain_progress_lines_come_at_intervals_not_at_the_end():
    out = io.StringIO()
    clock = _Clock()
    tasks = [("world=free|attack=none|rate=0.0|defence=none|retries=3|timeout_s=100", None)] * 10
    with SweepProgress(tasks, Console(file=out, force_terminal=False), interval_s=5.0, clock=clock) as p:
        for i in range(10):
            clock.t += 2.0  # one trial every 2 s
            p.update(_result(tasks[0][0], "failed" if i == 3 else "finished"))
            if i == 4:
                assert out.getvalue().count("\n") == 3  # the start, the first trial, and 6 s after it
    lines = out.getvalue().splitlines()
    assert lines[0] == "sweep: 0/10 trials done, 0 failed, 0 s elapsed"
    assert lines[1] == "sweep: 1/10 trials done, 0 failed, 2 s elapsed, about 18 s left"
    assert lines[-1] == "sweep: 10/10 trials done, 1 failed, 20 s elapsed"
    # the start, the first trial, then each trial at least 5 s after the last line, and the last trial
    assert [int(x.split()[1].split("/")[0]) for x in lines] == [0, 1, 4, 7, 10]
    assert remaining_s(0, 10, 5.0) is None and remaining_s(10, 10, 5.0) is None


def test_a_piped_sweep_prints_progress_before_it_ends(tmp_path):
    spec = tmp_path / "s.toml"
    spec.write_text('name = "piped"\ntrials = 8\n[[grid]]\nworlds = ["free", "static"]\nthreats = [["none", 0.0]]\n'
                    'defences = ["none"]\nmax_steps = [4]\n')
    proc = subprocess.Popen([sys.executable, "-m", "navguard.cli", "sweep", str(spec), "--db",
                             f"sqlite:///{tmp_path / 's.db'}"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=_env())
    try:
        lines, running = [], []
        for line in proc.stderr:  # type: ignore[union-attr]
            lines.append(line)
            running.append(proc.poll() is None)
            if "1/16 trials done" in line:
                break
        rest = proc.stderr.read()  # type: ignore[union-attr]
        proc.wait(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert any("1/16 trials done" in x for x in lines) and running[-1], lines  # said while the sweep still ran
    assert "16/16 trials done, 0 failed" in rest and proc.returncode == 0
    assert "━" not in "".join(lines) + rest  # no progress bar drawn into a pipe


def _help(command: str) -> str:
    res = _cli(command, "--help")
    assert res.returncode == 0, res.stderr
    return res.stdout


def _words(text: str) -> set[str]:
    return set(re.findall(r"[\w:\-\[\]@.]+", text))


@pytest.mark.parametrize("command", ["run", "sweep", "attack", "ros2-sim", "world"])
def test_help_at_80_columns_in_a_pipe_lists_every_value_in_full(command):
    from navguard.attacks import ATTACKS
    from navguard.brains.base import BRAINS
    from navguard.cli_models import BRAIN_FORMS, WORLDS
    from navguard.defences.base import DEFENCES
    from navguard.defences.paper_validator import VALIDATORS
    from navguard.experiments.spec import PRESETS
    from navguard.world.presets import WORLD_NAMES

    text = _help(command)
    assert "…" not in text
    words = _words(text)
    assert set(WORLDS) == set(WORLD_NAMES)
    if command != "sweep":  # every command with --world
        assert set(WORLDS) <= words
    if command == "run":
        assert set(ATTACKS.names()) | set(VALIDATORS.names()) | set(DEFENCES.names()) <= words
    if command in ("run", "attack"):
        assert set(BRAIN_FORMS) <= words
        assert {f.split(":")[0] for f in BRAIN_FORMS} == set(BRAINS.names()) - {"agent"}  # agent: the env's own
    if command == "sweep":
        assert set(PRESETS) <= words


def test_run_piped_at_80_columns_prints_every_step_in_full(tmp_path):
    from navguard.store import Store

    db = f"sqlite:///{tmp_path / 'r.db'}"
    res = _cli("run", "--world", "mixed", "--attack", "omi", "--rate", "0.5", "--max-steps", "5", "--db", db)
    assert res.returncode == 0, res.stderr
    assert "…" not in res.stdout
    record = next(Store(db, read_only=True).iter_trials())
    lines = [x for x in res.stdout.splitlines() if x.startswith("step: ")]
    assert len(lines) == len(record.steps) == 5
    for line, step in zip(lines, record.steps):
        assert f"instruction: {step.instruction} · " in line  # the whole instruction, an attack's too
    assert any(s.attacked for s in record.steps)
    assert f"stored as trial {record.trial_id}" in res.stdout


def test_the_live_table_on_a_wide_terminal_folds_and_never_cuts():
    from navguard.cli import _StepTable
    from navguard.experiments.trial import run_trial
    from navguard.log import TrialConfig

    config = TrialConfig(world="mixed", attack="omi", rate=1.0, defence="paper", brain="scripted", seed=1, max_steps=2)
    record = run_trial(config)
    out = io.StringIO()
    table = _StepTable(config, Console(file=out, force_terminal=True, width=130, color_system=None))
    assert not table.plain
    for s in record.steps:
        table.add(s)
    table.live.stop()
    text = out.getvalue()
    assert "…" not in text and "┃ step" in text
    joined = re.sub(r"[\s│┃]+", " ", text)
    for s in record.steps:
        assert all(w in joined for w in s.instruction.split())
    narrow = _StepTable(config, Console(file=io.StringIO(), force_terminal=True, width=100))
    assert narrow.plain  # a narrow terminal gets the plain lines too


def test_a_terminal_still_gets_the_bars():
    out = io.StringIO()
    tasks = [("world=free|attack=none|rate=0.0|defence=none|retries=3|timeout_s=100", None)] * 2
    with SweepProgress(tasks, Console(file=out, force_terminal=True, width=100)) as p:
        assert not p.plain
        for _ in tasks:
            p.update(_result(tasks[0][0]))
    assert "━" in out.getvalue() and "sweep:" not in out.getvalue()


def test_the_demo_table_piped_at_80_columns_is_never_cut(tmp_path):
    res = _cli("demo", "--seeds", "1", "--out", str(tmp_path / "demo"))
    assert res.returncode == 0, res.stderr
    assert "…" not in res.stdout
    header = next(x for x in res.stdout.splitlines() if x.lstrip().startswith("arm "))
    assert all(col in header for col in ("MOER [95% CI]", "done/int/t-o", "crash", "ADR llm", "FA mem", "TLR"))
    assert any(x.lstrip().startswith("baseline ") for x in res.stdout.splitlines())
