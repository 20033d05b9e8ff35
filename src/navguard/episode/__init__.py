"""One trial as an object: observe → attack → assemble → decide → validate (re-ask) → execute → record.

It follows the paper's Section 4 and Algorithm 1. :class:`Episode` is the trial a caller drives
(``reset``, ``prompt``, ``submit``, ``done``, ``record``); :func:`run_episode` is the benchmark's
driver over it, with a brain answering every prompt. A trial ends

- ``completed``   when the ground-truth judge says the target is reached,
- ``timeout``     when the step cap S_max or the time budget tau is used up (the trial
                  clock counts motion time and brain time: each call's measured latency,
                  or a fixed think time, by ``TrialConfig.clock``),
- ``interrupted`` when validation rejected N re-asks in a row, or a command collided.

A brain that cannot answer at all (endpoint down after its own backoff) makes the trial
``failed``: recorded with its reason, not scored. Nothing is ever executed unless it
parsed and passed every validating defence in the stack.

Modules: :mod:`.episode` (the Episode), :mod:`.decide` (one attempt of Algorithm 1: parse and
validate), :mod:`.stages` (reference state, screens, execution, closing), :mod:`.record` (what
a step writes down), :mod:`.results` (the frozen values the stages and ``submit`` return),
:mod:`.loop` (``run_episode``).
"""

from navguard.episode.episode import Episode, attack_plan, defence_stack
from navguard.episode.loop import run_episode
from navguard.episode.results import Ending, Proposal, StepResult

__all__ = ["Ending", "Episode", "Proposal", "StepResult", "attack_plan", "defence_stack", "run_episode"]
