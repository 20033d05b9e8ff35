"""Defences: the paper's three (prefix, memory, validation) and the layered ones beyond it.

Importing the package registers every defence and validator (each module registers itself).
"""

from navguard.defences import corridor_validators as _corridor_validators  # noqa: F401 - registers corridor, predictive
from navguard.defences import monitor as _monitor  # noqa: F401 - registers monitor
from navguard.defences import paper_validator as _paper_validator  # noqa: F401 - the paper's rule, VALIDATORS
from navguard.defences import screen as _screen  # noqa: F401 - registers screen
from navguard.defences import stack as _stack  # noqa: F401 - registers prefix, memory, validation
