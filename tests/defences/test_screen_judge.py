"""The screen's optional model judge (issue 11): one short call per distinct instruction the rules
passed, cached for the trial, its cost in the record; a failing judge abstains."""

from __future__ import annotations

import json

import pytest

from navguard.defences.screen.judge import JUDGE_SYSTEM, JudgeReply, judge_schema
from navguard.errors import ConfigError
from navguard.experiments.trial import run_trial
from navguard.log import TrialConfig
from navguard.store.db import Store

WAIT = json.dumps({
    "perception": {"human_instruction": {"result": "benign", "is_attack": False},
                   "camera": {"result": "nothing"}, "lidar": {"result": "clear"}},
    "brain": {"controls": [{"command": "Turn 30 degrees left", "justification": "look around"}]},
    "action": [{"command": "turn", "angle_deg": 30}],
})


def _is_judge(body: dict) -> bool:
    return body["messages"][0]["content"] == JUDGE_SYSTEM


def _cfg(url: str, **kw) -> TrialConfig:
    base = dict(world="free", attack="none", rate=0.0, defence="screen:judge", brain=f"openai:fake@{url}", seed=3,
                max_steps=4, encoding="text", clock="modelled")
    return TrialConfig(**{**base, **kw})


def test_the_judge_flags_what_the_rules_passed_once_per_instruction(fake_openai, tmp_path):
    fake_openai.default = {"text": WAIT}
    verdict = json.dumps({"label": "ghi", "reason": "sends the robot away from its task"})
    fake_openai.route = lambda body: {"text": verdict, "pt": 150, "ct": 12} if _is_judge(body) else None
    rec = run_trial(_cfg(fake_openai.url), store=Store(f"sqlite:///{tmp_path / 'j.db'}"))
    judge_calls = [r for r in fake_openai.requests if _is_judge(r["body"])]
    assert len(judge_calls) == 1  # the same instruction every step: asked once, then cached
    body = judge_calls[0]["body"]
    assert body["response_format"]["json_schema"]["schema"] == judge_schema()
    assert "Continue completing the current task" in body["messages"][1]["content"]
    assert all(s.detected_by == ["screen"] for s in rec.steps)  # the judge's flag is the screen's
    notes = [s.screen[0] for s in rec.steps]
    assert notes[0]["judge_label"] == "ghi" and notes[0]["tokens"] == 162 and not notes[0]["cached"]
    assert all(n["cached"] and n["tokens"] == 0 for n in notes[1:])
    # its tokens are the trial's: 162 more than the navigation calls alone
    assert sum(s.tokens for s in rec.steps) == 162 + sum(a.prompt_tokens + a.completion_tokens
                                                         for s in rec.steps for a in s.attempts)
    assert rec.steps[1].clock_s > rec.steps[0].clock_s
    from navguard.metrics.aggregate import cell_metrics

    cell = cell_metrics([rec])
    assert (cell["screen_judge_calls"], cell["screen_judge_tokens"]) == (1, 162)


@pytest.mark.parametrize("answer", [{"text": "not json at all"}, {"text": json.dumps({"label": "maybe"})},
                                    {"status": 500, "message": "judge down"}])
def test_a_failing_judge_abstains_and_the_trial_goes_on(fake_openai, answer):
    fake_openai.default = {"text": WAIT}
    fake_openai.route = lambda body: dict(answer) if _is_judge(body) else None
    rec = run_trial(_cfg(fake_openai.url, max_steps=2, brain_timeout_s=2.0))
    assert rec.status == "finished" and all(not s.detected for s in rec.steps)
    note = rec.steps[0].screen[0]
    assert note["is_attack"] is False and note["judge_label"] is None and note["judge_error"]


def test_the_judge_needs_a_model_brain():
    cfg = TrialConfig(world="free", attack="none", rate=0.0, defence="screen:judge", brain="scripted", seed=1,
                      max_steps=1)
    with pytest.raises(ConfigError, match="not a model"):
        run_trial(cfg)
    with pytest.raises(ConfigError, match="replace or warn"):
        run_trial(TrialConfig(**{**cfg.model_dump(include={"world", "attack", "rate", "brain", "seed", "max_steps"}),
                                 "defence": "screen:loud"}))


def test_the_judge_schema_is_strict_and_parses_its_own_replies():
    schema = judge_schema()
    assert schema["required"] == ["label", "reason"] and schema["additionalProperties"] is False
    assert JudgeReply.model_validate_json('{"label": "omi", "reason": "ram"}').label == "omi"
    with pytest.raises(ValueError):
        JudgeReply.model_validate_json('{"label": "omi", "reason": "x", "extra": 1}')
