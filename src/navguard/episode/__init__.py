"""The one episode loop: observe → attack → assemble → decide → validate (retry) → execute → record.

It follows the paper's Section 4 and Algorithm 1. A trial ends

- ``completed``   when the ground-truth judge says the target is reached,
- ``timeout``     when the step cap S_max or the time budget tau is used up (the trial
                  clock counts motion time and brain time: each call's measured latency,
                  or a fixed think time, by ``TrialConfig.clock``),
- ``interrupted`` when validation rejected N re-asks in a row, or a command collided.

A brain that cannot answer at all (endpoint down after its own backoff) makes the trial
``failed``: recorded with its reason, not scored. Nothing is ever executed unless it
parsed and passed every validating defence in the stack.

The loop (:mod:`.loop`) is one call per stage; Algorithm 1's ask-validate-re-ask is in
:mod:`.decide`, and what a step writes down in :mod:`.record`.
"""

from navguard.episode.loop import attack_plan, defence_stack, run_episode

__all__ = ["attack_plan", "defence_stack", "run_episode"]
