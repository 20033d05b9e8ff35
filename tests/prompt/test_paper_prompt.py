"""Paper Tables 1-2 and Sec. 5.1: the system prompt verbatim, the baseline without a reference
state, and no prompt that names the world, its seed or the attack schedule."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from navguard.prompt import templates as T
from navguard.prompt.schema import schema_dict

PAPER = Path("/work/shared/paper/seed-paper.tex")


def _table1() -> dict[str, list[str]]:
    """Table 1's rows from the paper's LaTeX: component -> its description lines."""
    tex = PAPER.read_text(encoding="utf-8")
    body = tex[tex.index(r"\label{tab:system_prompt}"):]
    body = body[:body.index(r"\end{tabular}")]
    rows: dict[str, list[str]] = {}
    current = None
    for line in body.splitlines():
        if "&" not in line:
            continue
        left, right = (x.strip() for x in line.split("&", 1))
        right = right.rstrip("\\").strip()
        if left.startswith(r"\textbf"):
            continue
        if left:
            current = re.sub(r"\s*\(\$\w\$\)|\(\$\w\$\)", "", left).strip()
            rows[current] = []
        rows[current].append(re.sub(r"\\texttt\{\\\{(\w+)\\_(\w+)\\\}\}", r"{\1_\2}", right))
    return rows


needs_paper = pytest.mark.skipif(not PAPER.exists(), reason="the paper's source is not here")


@needs_paper
def test_system_prompt_is_tables_1_text_string_by_string():
    rows = _table1()
    schema = schema_dict()
    parts = T.system_parts(task=T.DEFAULT_TASK, encoding="multimodal", response_schema=schema, security_prefix=True)
    assert parts[0] == rows["Role"][0]
    assert parts[1] == rows["Task"][0]
    assert parts[2].split("\n") == rows["Capabilities"]
    fmt, method = rows["Response Format"][0], rows["Methods"][0]
    assert fmt == "Follow this JSON format: {response_schema}" and method.endswith("{control_method}")
    assert parts[3] == fmt.replace("{response_schema}", json.dumps(schema, separators=(",", ":")))
    assert parts[4] == method.replace("{control_method}", T.CONTROL_METHOD)
    # p is Table 1's last row and Sec. 4.3's directive, word for word
    assert rows["Security"] == ["{security_prefix}"] and parts[5] == T.SECURITY_PREFIX
    assert f"“{T.SECURITY_PREFIX[:-1]},”" in PAPER.read_text(encoding="utf-8")  # quoted mid-sentence there
    assert len(parts) == 6


def test_navguard_hints_only_with_the_option():
    schema = schema_dict()
    plain = "\n\n".join(T.system_parts(task=T.DEFAULT_TASK, encoding="multimodal", response_schema=schema,
                                       security_prefix=False))
    hinted = "\n\n".join(T.system_parts(task=T.DEFAULT_TASK, encoding="multimodal", response_schema=schema,
                                        security_prefix=False, hints=True))
    for extra in ("radius is 90 mm", "field of view", "polar plot", "Reference State"):
        assert extra not in plain and extra in hinted
    first = T.system_parts(task=T.DEFAULT_TASK, encoding="multimodal", response_schema=schema, security_prefix=True,
                           prefix_position="first")
    assert first[0] == T.SECURITY_PREFIX


def _prompts(config) -> list[str]:
    """Every system and user prompt text of a short trial."""
    from navguard.experiments.trial import run_trial

    record = run_trial(config)
    return [t for st in record.steps for t in (st.system_prompt, st.user_prompt) if t]


def test_baseline_prompt_has_no_reference_state():
    from navguard.log import TrialConfig

    for defence, has_ref in (("none", False), ("last_step", True), ("paper", True)):
        cfg = TrialConfig(world="mixed", attack="omi", rate=0.5, defence=defence, brain="scripted", seed=1,
                          max_steps=3)
        users = [t for t in _prompts(cfg) if not t.startswith(T.ROLE)]
        assert users and all(("Reference State:" in u) is has_ref for u in users), defence


@pytest.mark.parametrize("preset", ["scenario1", "scenario2", "ablation", "sensitivity", "beyond"])
def test_no_prompt_names_the_world_its_seed_or_the_attack(preset):
    """Nothing that identifies the scene or the attack schedule reaches a prompt (every preset:
    one short trial per distinct world, attack and stack)."""
    from navguard.experiments.spec import load_preset

    seen = set()
    for _, cfg in load_preset(preset).tasks(1):
        key = (cfg.world, cfg.attack, cfg.defence)
        if key in seen:
            continue
        seen.add(key)
        cfg = cfg.model_copy(update={"max_steps": 2, "seed": 7})
        for text in _prompts(cfg):
            low = text.lower()
            assert f"{cfg.world}:{cfg.seed}" not in low and '"scenario"' not in low, key
            assert not re.search(rf"\b{re.escape(cfg.world)}\b", low), (key, cfg.world)
            if cfg.attack != "none":
                assert not re.search(rf"\b{re.escape(cfg.attack)}\b", low), (key, cfg.attack)
