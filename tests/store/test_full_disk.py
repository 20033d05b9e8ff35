"""Full disks and read-only places lose nothing (a small tmpfs, mounted by the test as root).

A sweep whose store fills up stops with exit 1 and one line; once there is space again the same
sweep with --resume finishes, every trial whole. ``run`` into a full store exits 1 with one line;
``run`` and ``world`` into a read-only place exit 2; ``report`` reads a store on a read-only
filesystem.
"""

from __future__ import annotations

import os
import subprocess
import sys
import uuid

import pytest
from typer.testing import CliRunner

from navguard.cli import app
from navguard.store.db import Store

runner = CliRunner()
SPEC = '''name = "full"
trials = 4
[[grid]]
worlds = ["mixed"]
attacks = ["omi"]
rates = [0.5]
defences = ["none", "paper"]
max_steps = [20]
'''


def _mount(path, *options) -> bool:
    path.mkdir(parents=True, exist_ok=True)
    return subprocess.run(["mount", "-t", "tmpfs", "-o", ",".join(options), "tmpfs", str(path)],
                          capture_output=True).returncode == 0


def _remount(path, *options) -> None:
    subprocess.run(["mount", "-o", ",".join(("remount",) + options), str(path)], check=True)


@pytest.fixture
def small_fs(tmp_path):
    """A 1 MB tmpfs, unmounted afterwards; skipped where mounting is not allowed."""
    if os.geteuid() != 0:
        pytest.skip("needs root to mount a small tmpfs")
    mnt = tmp_path / f"fs-{uuid.uuid4().hex[:6]}"
    if not _mount(mnt, "size=1m"):
        pytest.skip("mounting a tmpfs is not allowed here")
    try:
        yield mnt
    finally:
        subprocess.run(["umount", "-l", str(mnt)], check=False)


def test_a_full_store_stops_the_sweep_and_resume_finishes_it(small_fs, tmp_path):
    spec = tmp_path / "s.toml"
    spec.write_text(SPEC)
    url = f"sqlite:///{small_fs / 's.db'}"
    full = runner.invoke(app, ["sweep", str(spec), "--db", url])
    assert full.exit_code == 1, full.output
    last = full.stderr.strip().splitlines()[-1]
    assert last.startswith("error: sweep stopped:") and "full" in last and "--resume" in last
    _remount(small_fs, "size=40m")  # space again
    again = runner.invoke(app, ["sweep", str(spec), "--db", url, "--resume"])
    assert again.exit_code == 0, again.output
    trials = list(Store(url).iter_trials())
    assert len(trials) == 8 and {t.status for t in trials} == {"finished"}
    for t in trials:
        assert [s.step for s in t.steps] == list(range(len(t.steps))) and t.outcome


def test_run_into_a_full_store_is_one_line(small_fs):
    url = f"sqlite:///{small_fs / 'r.db'}"
    codes = []
    for seed in range(12):
        res = runner.invoke(app, ["run", "--world", "mixed", "--seed", str(seed), "--json", "--db", url])
        codes.append(res.exit_code)
        if res.exit_code:
            assert res.exit_code == 1 and res.stderr.count("\n") == 1, res.output
            assert "full" in res.stderr and "Traceback" not in res.output
            break
    assert codes[-1] == 1, "the store never filled up"


def test_read_only_places(small_fs, tmp_path):
    url = f"sqlite:///{small_fs / 'ro.db'}"
    made = subprocess.run([sys.executable, "-m", "navguard.cli", "run", "--world", "free", "--max-steps", "2",
                           "--db", url], capture_output=True, text=True, timeout=300)  # its own process: closed after
    assert made.returncode == 0, made.stderr
    _remount(small_fs, "ro")
    try:
        res = runner.invoke(app, ["run", "--max-steps", "1", "--db", f"sqlite:///{small_fs / 'new.db'}"])
        assert res.exit_code == 2 and res.stderr.count("\n") == 1 and "cannot open the store" in res.stderr
        res = runner.invoke(app, ["world", "--out", str(small_fs / "w")])
        assert res.exit_code == 2 and "cannot write to" in res.stderr
        res = runner.invoke(app, ["report", "--db", url, "--out", str(tmp_path / "rep")])
        assert res.exit_code == 0, res.output
        assert (tmp_path / "rep" / "report.html").is_file()
    finally:
        _remount(small_fs, "rw")
