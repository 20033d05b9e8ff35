"""What the report's words say: every cells column has its unit, and the scripted pilot, which
reads no prompt, is not described with a model's prompt encoding and sampling knobs."""

from __future__ import annotations

from report_data import fabricate

from navguard.report.sweep_report import METRICS, UNITS, build_report

SETTINGS = {"clock": "modelled", "think_time_s": 4.7, "encoding": "multimodal", "temperature": 0.0, "max_tokens": 1024}


def test_the_scripted_pilot_is_not_labelled_with_a_prompt_encoding(tmp_path):
    result = fabricate("scenario1")
    result["run_settings"] = [{"brain": "scripted", **SETTINGS},
                              {"brain": "openai:gpt-4o", **SETTINGS, "clock": "measured"}]
    text = build_report(result, tmp_path).read_text(encoding="utf-8")
    scripted = text[text.index("<b>scripted</b>: clock"):text.index("<b>openai:gpt-4o</b>")]
    assert "encoding multimodal" not in scripted and "temperature 0.0" not in scripted
    assert "not the prompt" in scripted and "do not apply" in scripted
    model = text[text.index("<b>openai:gpt-4o</b>: clock"):]
    assert "encoding multimodal, temperature 0.0, max_tokens 1024" in model


def test_collisions_carry_a_unit(tmp_path):
    from navguard.metrics.registry import LABELS

    assert "count per trial" in LABELS["collisions"] and UNITS["collisions"] == "collisions per trial"
    text = build_report(fabricate("scenario1"), tmp_path).read_text(encoding="utf-8")
    assert "<th>Collisions (count per trial)</th>" in text
    assert len(set(METRICS)) == len(METRICS)  # each metric in exactly one of the three tables
