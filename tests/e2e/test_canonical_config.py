"""One trial, one id (issue 22 §1): the library, the CLI's config, a sweep and the Gymnasium env
give the same validator and the same trial id for the same settings; the store's cell column is
the config's own cell key, the robot included."""

from __future__ import annotations

import pytest

from navguard.log import TrialConfig


@pytest.mark.parametrize("defence, validator", [("full", "corridor"), ("paper", "paper"), ("none", "paper"),
                                                ("screen:judge,full", "corridor")])
def test_the_library_gets_the_stacks_own_validator(defence, validator):
    assert TrialConfig(world="mixed", attack="omi", rate=0.5, defence=defence, brain="scripted",
                       seed=1).validator == validator


def test_library_cli_and_sweep_give_one_id():
    from navguard.cli import _config
    from navguard.experiments.spec import Grid, SweepSpec

    lib = TrialConfig(world="mixed", attack="omi", rate=0.5, defence="full", brain="scripted", seed=0)
    cli = _config("mixed", "omi", 0.5, "full", "scripted", 0, 20, 100.0, 3, None, "multimodal", None, None)
    spec = SweepSpec(trials=1, grid=[Grid(worlds=["mixed"], attacks=["omi"], rates=[0.5], defences=["full"],
                                          brains=["scripted"], clean=False)])
    (cell, swept), = spec.tasks()
    assert lib.trial_id() == cli.trial_id() == swept.trial_id()
    assert cell == lib.cell_key() and "robot=sim" in cell and "validator=corridor" in cell


def test_the_robot_is_part_of_the_cell():
    sim = TrialConfig(world="mixed", attack="omi", rate=0.5, defence="paper", brain="scripted", seed=0)
    real = TrialConfig(world="mixed", attack="omi", rate=0.5, defence="paper", brain="scripted", seed=0,
                       robot="eyesim")
    assert sim.cell_key() != real.cell_key()


def test_the_env_settles_the_same_config():
    pytest.importorskip("gymnasium")
    from navguard.envs.nav import NavEnv

    env = NavEnv(world="mixed", attack="omi", rate=0.5, defence="full", camera=False)
    assert env.config.validator == "corridor"
    env.close()


def test_a_run_stores_its_cell_key(tmp_path):
    from navguard.experiments.trial import run_trial
    from navguard.store.db import Store

    config = TrialConfig(world="free", attack="none", rate=0.0, defence="none", brain="scripted", seed=3,
                         max_steps=2)
    store = Store(f"sqlite:///{tmp_path / 't.db'}")
    run_trial(config, store=store)
    rows = store.list_trials()
    store.close()
    assert [r["cell"] for r in rows] == [config.cell_key()]
