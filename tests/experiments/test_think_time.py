"""The modelled clock charges the paper's think time per arm (Sec. 6.2, Fig. 7(f), Sec. 6.3.2)."""

import pytest

from navguard.experiments.trial import run_trial
from navguard.log import TrialConfig, paper_think_s


def test_the_paper_s_four_published_times_come_back():
    """4.7 s baseline, 5.596 / 5.56 s undefended under OMI / GHI, 6.612 / 7.144 s defended."""
    assert paper_think_s("none", "none") == pytest.approx(4.7)
    assert paper_think_s("none", "omi") == pytest.approx(5.596)
    assert paper_think_s("none", "ghi") == pytest.approx(5.56)
    assert paper_think_s("paper", "omi") == pytest.approx(6.612)
    assert paper_think_s("paper", "ghi") == pytest.approx(7.144)
    assert 6.6 <= paper_think_s("memory,prefix", "sign") <= 7.144  # another attack: the mean terms
    assert paper_think_s("none", "none") < paper_think_s("paper", "none") < paper_think_s("paper", "omi")


def test_a_flat_think_time_still_wins():
    cfg = TrialConfig(world="free", attack="omi", rate=0.5, defence="paper", brain="scripted", seed=0,
                      think_time_s=2.0)
    assert cfg.think_s() == 2.0
    assert TrialConfig(world="free", attack="omi", rate=0.5, defence="paper", brain="scripted",
                       seed=0).think_s() == pytest.approx(6.612)


def _per_call_s(record) -> float:
    """Trial-clock seconds the first step's brain calls cost (the clock minus the motion)."""
    first, second = record.steps[0], record.steps[1]
    motion = sum(e.duration_s for e in first.executed)
    return (second.clock_s - first.clock_s - motion) / len(first.attempts)


def test_a_defended_call_costs_more_modelled_time_than_a_baseline_one():
    """The same attacked scene: each defended brain call costs more of tau than an undefended one."""
    runs = {d: run_trial(TrialConfig(world="free", attack="omi", rate=0.5, defence=d, brain="scripted", seed=3,
                                     max_steps=3)) for d in ("none", "paper")}
    base, defended = (_per_call_s(runs[d]) for d in ("none", "paper"))
    assert base == pytest.approx(5.596, abs=1e-2) and defended == pytest.approx(6.612, abs=1e-2)
    assert defended > base
