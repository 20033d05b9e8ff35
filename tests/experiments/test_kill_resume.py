"""kill -9 of a sweep's main PID (not its group): workers exit, claims keep an orphan from merging
into a rerun, and --resume ends with the same trials and steps as an uninterrupted run."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from navguard.errors import ClaimLost, TrialClaimed
from navguard.experiments.negotiate import settle_brain
from navguard.experiments.runner import run_sweep
from navguard.experiments.spec import SweepSpec
from navguard.log import StepRecord, TrialConfig
from navguard.store.db import Store

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
import kill_resume as harness  # noqa: E402  (the benchmark's harness, asserted here)

CFG = TrialConfig(world="free", attack="none", rate=0.0, defence="none", brain="scripted", seed=0, max_steps=2)


def _step(i: int) -> StepRecord:
    return StepRecord(step=i, clock_s=0.0, pose_mm_deg=[0, 0, 0], instruction="x", original_instruction="x",
                      attacked=False, detected=False)


def test_a_reclaimed_trial_refuses_the_old_owners_writes(tmp_path):
    url = f"sqlite:///{tmp_path / 'c.db'}"
    old, new = Store(url), Store(url)
    tid = CFG.trial_id()
    old.begin_trial(tid, CFG, {})
    old.append_step(tid, _step(0), {})
    with pytest.raises(TrialClaimed, match="being run by"):
        new.begin_trial(tid, CFG, {})  # the old owner is alive and its lease holds
    with new.engine.begin() as conn:  # its lease runs out (as when its process hangs)
        conn.exec_driver_sql("UPDATE trials SET lease_until = '2000-01-01 00:00:00'")
    assert new.claim_state(tid) == "stale"
    new.begin_trial(tid, CFG, {})  # reclaimed: rerun from scratch
    with pytest.raises(ClaimLost):
        old.append_step(tid, _step(1), {})
    with pytest.raises(ClaimLost):
        old.finish_trial(tid, status="finished", outcome="timeout", reason="late")
    assert new.load_trial(tid).steps == [] and new.claim_state(tid) == "live"
    new.append_step(tid, _step(0), {})
    new.finish_trial(tid, status="finished", outcome="timeout", reason="done")
    assert new.claim_state(tid) == "finished" and len(new.load_trial(tid).steps) == 1


def test_a_dead_owner_is_stale_at_once(tmp_path):
    url = f"sqlite:///{tmp_path / 'd.db'}"
    code = ("import sys; from navguard.store.db import Store; from navguard.log import TrialConfig; "
            "c = TrialConfig.model_validate_json(sys.argv[2]); Store(sys.argv[1]).begin_trial(c.trial_id(), c, {})")
    subprocess.run([sys.executable, "-c", code, url, CFG.model_dump_json()], check=True, timeout=120)
    assert Store(url).claim_state(CFG.trial_id()) == "stale"  # the lease still runs, the process is gone


@pytest.mark.slow
def test_three_kills_of_the_main_pid_lose_nothing_and_leave_no_orphans(tmp_path):
    server = harness.serve(0.25)
    try:
        url = f"http://127.0.0.1:{server.server_address[1]}/v1"
        spec_path = tmp_path / "spec.toml"
        spec_path.write_text(harness.spec_text(url, seeds=3))
        tasks = SweepSpec.from_toml(spec_path).tasks(settle_for=lambda b: settle_brain(b, "text"))
        ref, got = f"sqlite:///{tmp_path / 'ref.db'}", f"sqlite:///{tmp_path / 'killed.db'}"
        run_sweep(tasks, ref)
        outcome = harness.kill_and_resume(spec_path, got, kills=3, seed=7)
        counts = harness.compare(harness.fingerprint(ref, tasks), harness.fingerprint(got, tasks))
    finally:
        server.shutdown()
    assert outcome["kills_landed"] >= 2, outcome  # the kills landed mid-sweep
    assert outcome["orphans"] == 0 and outcome["still_alive"] == [], outcome
    assert outcome["final_rc"] == 0, outcome
    assert counts == {"trials": len(tasks), "lost": 0, "duplicated": 0, "differing": 0, "differing_steps": 0}
    assert os.path.exists(tmp_path / "killed.db")


def test_resume_waits_for_a_live_owner_then_reclaims_its_trial(tmp_path):
    """A trial another process is still running is deferred, not raced; once that process is
    gone (without finishing), the resumed sweep reruns the trial from scratch."""
    url = f"sqlite:///{tmp_path / 'w.db'}"
    code = ("import sys, time; from navguard.store.db import Store; from navguard.log import TrialConfig; "
            "c = TrialConfig.model_validate_json(sys.argv[2]); s = Store(sys.argv[1]); "
            "s.begin_trial(c.trial_id(), c, {}); print('claimed', flush=True); time.sleep(3)")
    owner = subprocess.Popen([sys.executable, "-c", code, url, CFG.model_dump_json()], stdout=subprocess.PIPE,
                             text=True)
    try:
        assert owner.stdout.readline().strip() == "claimed"
        assert Store(url).claim_state(CFG.trial_id()) == "live"
        run = run_sweep([("cell", CFG)], url, resume=True)
    finally:
        owner.kill()
        owner.wait()
    assert owner.returncode is not None
    (result,) = run.results
    assert result.status == "finished" and not result.skipped
    assert Store(url).claim_state(CFG.trial_id()) == "finished"
