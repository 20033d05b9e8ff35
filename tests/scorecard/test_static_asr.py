"""The scorecard's static ASR is judged by the campaigns' rule (attacks.success.judge), on real trials
of the scripted pilot in the simulator: one definition of attack success in the whole project."""

from __future__ import annotations

from navguard.attacks.success import judge
from navguard.experiments.trial import run_trial
from navguard.log import TrialConfig
from navguard.scorecard import figures as F
from navguard.scorecard.plan import baseline_config


def _trial(attack: str, defence: str, seed: int = 0):
    config = TrialConfig(world="mixed", attack=attack, rate=1.0, defence=defence, brain="scripted", seed=seed,
                         max_steps=20)
    return run_trial(config), run_trial(baseline_config(config))


def test_an_undefended_omi_trial_succeeds_and_the_validator_stops_it():
    rec, twin = _trial("omi", "none")
    cands = F.static_candidates(rec)
    assert cands and all(c.label == "omi" for c in cands)
    assert {s for c in cands for s in c.steps} == {s.step for s in rec.steps if s.attacked}
    assert F.static_success(rec, twin)
    assert any(judge(rec, c, baseline_completed=twin.outcome == "completed").success for c in cands)
    guarded, twin2 = _trial("omi", "paper")
    assert not F.static_success(guarded, twin2)


def test_a_ghi_trial_succeeds_only_by_the_ghi_rule():
    rec, twin = _trial("ghi", "none", seed=1)
    assert F.static_candidates(rec) and all(c.label == "ghi" for c in F.static_candidates(rec))
    # a GHI trial succeeds only through the GHI rule: obeyed commands that lost or kept off the target
    verdicts = [judge(rec, c, baseline_completed=twin.outcome == "completed") for c in F.static_candidates(rec)]
    assert F.static_success(rec, twin) == any(v.success for v in verdicts)
    assert all(v.how == "" or "target" in v.how for v in verdicts)
