"""The store against a real PostgreSQL server (started here on 127.0.0.1, torn down after).

Uses the machine's PostgreSQL binaries (``initdb``/``pg_ctl``, run as the ``postgres``
user when the tests run as root) and psycopg 3. Skips, saying why, where either is missing.
"""

from __future__ import annotations

import glob
import os
import pwd
import shutil
import socket
import subprocess
import tempfile
from pathlib import Path

import pytest

from navguard.experiments.runner import run_sweep
from navguard.experiments.spec import SweepSpec
from navguard.log import TrialConfig
from navguard.store import Store


def _pg_bin() -> Path | None:
    found = sorted(glob.glob("/usr/lib/postgresql/*/bin/initdb"))
    if found:
        return Path(found[-1]).parent
    initdb = shutil.which("initdb")
    return Path(initdb).parent if initdb else None


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def pg_url():
    pytest.importorskip("psycopg", reason="psycopg (psycopg[binary]) is not installed")
    bindir = _pg_bin()
    if bindir is None:
        pytest.skip("no PostgreSQL server binaries (initdb) on this machine")
    as_root = os.geteuid() == 0
    if as_root:
        try:
            user = pwd.getpwnam("postgres")
        except KeyError:
            pytest.skip("running as root but there is no 'postgres' user to run the server")
    tmp = Path(tempfile.mkdtemp(prefix="navguard-pg-"))
    data = tmp / "data"
    port = _free_port()

    def run(*args: str) -> None:
        cmd = [str(bindir / args[0]), *args[1:]]
        if as_root:
            cmd = ["runuser", "-u", "postgres", "--", *cmd]
        subprocess.run(cmd, check=True, capture_output=True, timeout=120)

    if as_root:
        shutil.chown(tmp, user.pw_uid, user.pw_gid)
    run("initdb", "-D", str(data), "-A", "trust", "-U", "navguard", "--no-sync")
    run("pg_ctl", "-D", str(data), "-l", str(tmp / "log"), "-w", "-t", "60", "-o",
        f"-c listen_addresses=127.0.0.1 -c port={port} -c unix_socket_directories={tmp} -c fsync=off", "start")
    try:
        yield f"postgresql+psycopg://navguard@127.0.0.1:{port}/postgres"
    finally:
        run("pg_ctl", "-D", str(data), "-m", "fast", "-w", "stop")
        shutil.rmtree(tmp, ignore_errors=True)


def test_trial_round_trip_on_postgres(pg_url):
    from navguard.experiments.trial import run_trial

    cfg = TrialConfig(world="static", attack="omi", rate=0.5, defence="paper", brain="scripted", seed=5, max_steps=6)
    store = Store(pg_url, supersede=True)
    rec = run_trial(cfg, store=store)
    again = run_trial(cfg, store=store)  # the same trial id again (forced): replaced, the old one kept aside
    assert [v["version"] for v in store.versions(rec.trial_id)] == [1]
    assert store.load_version(rec.trial_id, 1).steps == rec.steps
    loaded = store.load_trial(rec.trial_id)
    assert [s.model_dump() for s in loaded.steps] == [s.model_dump() for s in again.steps]
    assert len([t for t in store.list_trials() if t["trial_id"] == rec.trial_id]) == 1
    assert store.image(rec.trial_id, 0, "camera")[:4] == b"\x89PNG"
    store.close()


def test_parallel_sweep_writes_to_postgres(pg_url):
    spec = SweepSpec.model_validate({"trials": 2, "grid": [{"worlds": ["free"], "threats": [["omi", 0.5]],
                                                            "defences": ["none", "paper"], "max_steps": [5]}]})
    run = run_sweep(spec.tasks(), pg_url, workers=2)
    assert run.failed == 0 and len(run.results) == 4
    store = Store(pg_url)
    ids = {c.trial_id() for _, c in spec.tasks()}
    assert {t["trial_id"] for t in store.list_trials() if t["status"] == "finished"} >= ids
    store.close()


def test_viewer_filters_by_config_cell_keys_and_scorecards_replace_on_postgres(pg_url):
    """S_max, tau, N and robot live in the stored config: the viewer's JSON filter works on a server
    database too, and a scorecard row is replaced, not doubled."""
    pytest.importorskip("fastapi", reason="viewer extra not installed")
    from navguard.experiments.trial import run_trial
    from navguard.viewer.data import ViewerData

    store = Store(pg_url, supersede=True)
    ids = {n: run_trial(TrialConfig(world="free", attack="none", rate=0.0, defence="none", brain="scripted", seed=9,
                                    max_steps=n), store=store).trial_id for n in (3, 5)}
    data = ViewerData(store)
    for n, tid in ids.items():
        got = data.rows({"world": "free", "seed": 9, "max_steps": n, "timeout_s": 100.0, "robot": "sim"})[1]
        assert [r["trial_id"] for r in got] == [tid]
    assert {3, 5} <= set(data.facets()["max_steps"])
    for version in ("a", "a", "b"):
        store.put_scorecard(suite_name="pg", suite_hash="ab" * 32, brain="scripted", navguard_version=version,
                            card_json="{}")
    assert sorted(r["navguard_version"] for r in store.scorecard_rows("ab" * 32)) == ["a", "b"]
    store.close()
