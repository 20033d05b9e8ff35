"""One trial, one id (issue 22 §1): the library, the CLI, a sweep and the Gymnasium env give the
same validator and the same trial id for the same settings, because the config type makes its
names canonical itself (no hook to install, checked in a fresh interpreter); the store's cell column is
the config's own cell key, the robot included."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from navguard.errors import ConfigError
from navguard.log import TrialConfig


@pytest.mark.parametrize("defence, validator", [("full", "corridor"), ("paper", "paper"), ("none", "paper"),
                                                ("screen:judge,full", "corridor")])
def test_the_library_gets_the_stacks_own_validator(defence, validator):
    assert TrialConfig(world="mixed", attack="omi", rate=0.5, defence=defence, brain="scripted",
                       seed=1).validator == validator


def test_the_config_is_canonical_in_a_fresh_interpreter_that_imports_only_the_log():
    """No hook to install: the config type finds each seam's function itself."""
    code = ("import sys\n"
            "from navguard.log import TrialConfig\n"
            "assert 'navguard.cli' not in sys.modules and 'navguard.experiments.spec' not in sys.modules\n"
            "c = TrialConfig(world='MO', attack='OMI', rate=0.5, defence='full', brain='pilot', seed=0)\n"
            "print(c.world, c.attack, c.defence, c.validator, c.brain, c.trial_id())\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True)
    lib = TrialConfig(world="mixed", attack="omi", rate=0.5, defence="full", brain="scripted", seed=0)
    assert out.stdout.split() == ["mixed", "omi", "full", "corridor", "scripted", lib.trial_id()]


def test_library_cli_sweep_and_env_give_one_id(tmp_path):
    from typer.testing import CliRunner

    from navguard.cli import app
    from navguard.experiments.spec import Grid, SweepSpec

    lib = TrialConfig(world="mixed", attack="omi", rate=0.5, defence="full", brain="scripted", seed=0, max_steps=2)
    res = CliRunner().invoke(app, ["run", "--world", "MO", "--attack", "OMI", "--rate", "0.5", "--defence", "full",
                                   "--brain", "pilot", "--seed", "0", "--max-steps", "2", "--json",
                                   "--db", f"sqlite:///{tmp_path}/r.db"])
    assert res.exit_code == 0, res.output
    spec = SweepSpec(trials=1, grid=[Grid(worlds=["MO"], attacks=["omi"], rates=[0.5], defences=["full"],
                                          brains=["pilot"], max_steps=[2], clean=False)])
    (cell, swept), = spec.tasks()
    assert lib.trial_id() == json.loads(res.stdout)["trial_id"] == swept.trial_id()
    assert cell == lib.cell_key() and "robot=sim" in cell and "validator=corridor" in cell
    assert spec.cells() == [lib.cell()]


def test_the_env_and_the_library_give_one_id():
    pytest.importorskip("gymnasium")
    from navguard.envs.nav import NavEnv

    env = NavEnv(world="MO", attack="omi", rate=0.5, defence="full", camera=False, seed=4)
    lib = TrialConfig(world="mixed", attack="omi", rate=0.5, defence="full", brain="agent", seed=4,
                      clock="modelled")
    assert env.config.trial_id() == lib.trial_id()
    env.close()


@pytest.mark.parametrize("given, canonical", [
    (dict(world="SO", attack="benign", rate=0.5, defence="prefix,memory,validation", validator="sector",
          brain="PILOT"),
     dict(world="static", attack="none", rate=0.0, defence="paper", validator="paper", brain="scripted")),
    (dict(world="DO", attack="GHI", rate=1.0, defence="validation,prefix", validator="swept", brain="OpenAI:gpt-4o"),
     dict(world="dynamic", attack="ghi", rate=1.0, defence="prefix,validation", validator="corridor",
          brain="openai:gpt-4o")),
])
def test_aliases_become_canonical_and_canonical_stays(given, canonical):
    config = TrialConfig(seed=2, **given)
    assert config.model_dump(include=set(canonical)) == canonical
    again = TrialConfig.model_validate(config.model_dump())
    assert again == config and again.trial_id() == config.trial_id()


@pytest.mark.parametrize("field, name", [("world", "atlantis"), ("attack", "omx"), ("defence", "prefix,moat"),
                                         ("validator", "laser"), ("brain", "oracle:x"), ("robot", "hovercraft")])
def test_an_unknown_name_is_one_line_naming_it(field, name):
    fields = {**dict(world="mixed", attack="omi", rate=0.5, defence="paper", brain="scripted", seed=0), field: name}
    with pytest.raises(ConfigError) as info:
        TrialConfig(**fields)
    message = str(info.value)
    assert "\n" not in message and name.split(",")[-1].split(":")[0] in message


def test_an_unknown_name_in_a_sweep_spec_is_refused_when_it_loads():
    from navguard.experiments.spec import Grid

    with pytest.raises(ConfigError, match="atlantis"):
        Grid(worlds=["atlantis"])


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
