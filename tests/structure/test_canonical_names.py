"""The table of each seam's canonical-name function (navguard.registry.CANONICAL_NAMES): every entry
names a function that exists, takes a name to its canonical form and leaves a canonical name as it is."""

from __future__ import annotations

import importlib

import pytest

from navguard.errors import ConfigError
from navguard.registry import CANONICAL_NAMES, canonical_name

ALIASES = {"world": ("MO", "mixed"), "attack": ("OMI", "omi"), "defence": ("validation,prefix,memory", "paper"),
           "default_validator": ("full", "corridor"), "validator": ("sector", "paper"),
           "brain": ("pilot", "scripted"), "robot": ("sim", "sim")}


def test_every_seam_of_the_table_is_exercised_here():
    assert set(CANONICAL_NAMES) == set(ALIASES)


@pytest.mark.parametrize("seam", sorted(ALIASES))
def test_each_entry_is_a_function_of_its_module(seam):
    module, _, function = CANONICAL_NAMES[seam].partition(":")
    assert callable(getattr(importlib.import_module(module), function))


@pytest.mark.parametrize("seam", sorted(ALIASES))
def test_each_function_makes_an_alias_canonical_and_keeps_a_canonical_name(seam):
    alias, canonical = ALIASES[seam]
    assert canonical_name(seam, alias) == canonical
    if seam != "default_validator":  # its answer is a validator, not a stack
        assert canonical_name(seam, canonical) == canonical


@pytest.mark.parametrize("seam", ["world", "attack", "defence", "validator", "brain", "robot"])
def test_an_unknown_name_is_a_config_error_naming_it(seam):
    with pytest.raises(ConfigError, match="zzz"):
        canonical_name(seam, "zzz")
