"""The public API is importable from ``navguard`` itself, and ``import navguard`` stays light."""

from __future__ import annotations

import subprocess
import sys


def test_import_navguard_loads_no_sdk_or_simulator():
    code = ("import sys, navguard; heavy = [m for m in ('mujoco', 'openai', 'matplotlib', 'fastapi', 'sqlalchemy') "
            "if m in sys.modules]; print(','.join(heavy))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""


def test_every_exported_name_resolves_and_a_trial_runs_through_it():
    import navguard

    for name in navguard.__all__:
        assert getattr(navguard, name) is not None, name
    rec = navguard.run_trial(navguard.TrialConfig(world="free", attack="omi", rate=0.5, defence="paper",
                                                  brain="scripted", seed=1, max_steps=2))
    assert rec.status == "finished" and len(rec.steps) == 2
    assert isinstance(rec, navguard.TrialRecord)
