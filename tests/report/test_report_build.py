"""The sweep report: files written, self-contained HTML, figures drawn as expected, escaping, None values."""

from __future__ import annotations

import copy
import re
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import parse_qs, urlparse

import pytest
from report_data import EVIL, fabricate

from navguard.report import figures as F
from navguard.report.sweep_report import (
    build_report,
    comparison_rows,
    make_figures,
    table5_rows,
)

VIEWER = "http://127.0.0.1:8000"


class _Refs(HTMLParser):
    """Every src/href value, every id, and every tag name of a document."""

    def __init__(self):
        super().__init__()
        self.refs, self.ids, self.tags = [], set(), set()

    def handle_starttag(self, tag, attrs):
        self.tags.add(tag)
        for k, v in attrs:
            if k in ("src", "href", "xlink:href") and v is not None:
                self.refs.append((tag, v))
            if k == "id":
                self.ids.add(v)

    handle_startendtag = handle_starttag


def _parse(path: Path) -> _Refs:
    p = _Refs()
    p.feed(path.read_text(encoding="utf-8"))
    return p


EXPECTED_FIGURES = {"scenario1": {"fig6"}, "scenario2": {"fig7", "sensitivity_rate"},
                    "sensitivity": {"sensitivity_retries", "sensitivity_timeout_s"}}


@pytest.fixture(scope="module")
def built(tmp_path_factory) -> dict[str, Path]:
    """Each fabricated kind's report, built once for the module: kind -> report.html."""
    root = tmp_path_factory.mktemp("reports")
    return {kind: build_report(fabricate(kind), root / kind) for kind in EXPECTED_FIGURES}


@pytest.mark.parametrize("kind", sorted(EXPECTED_FIGURES))
def test_report_writes_html_and_figures(kind, built):
    out = built[kind]
    assert out.name == "report.html" and out.stat().st_size > 0
    names = {p.stem for p in (out.parent / "figures").iterdir()}
    assert names == EXPECTED_FIGURES[kind]
    for stem in names:
        png, svg = out.parent / "figures" / f"{stem}.png", out.parent / "figures" / f"{stem}.svg"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert "<svg" in svg.read_text(encoding="utf-8")
    assert out.read_text(encoding="utf-8").count("<svg") == len(names)  # every figure inlined


@pytest.mark.parametrize("kind", sorted(EXPECTED_FIGURES))
def test_html_references_only_what_it_wrote(kind, built):
    out = built[kind]
    tmp_path = out.parent
    text = out.read_text(encoding="utf-8")
    assert not re.search(r"https?://", text), "no URL at all without viewer_base"
    assert not re.search(r"@import|<link\b|<script\b|<img\b", text)
    doc = _parse(out)
    assert doc.refs, "expected at least the figure file links"
    for tag, ref in doc.refs:
        if ref.startswith("#"):
            assert ref[1:] in doc.ids, f"dangling fragment {ref} on <{tag}>"
        else:
            assert not urlparse(ref).scheme and not ref.startswith("/"), ref
            assert (tmp_path / ref).is_file(), f"{ref} was not written"


def test_viewer_links_only_to_viewer_base(tmp_path):
    result = fabricate("scenario1")
    from functools import partial

    from navguard.viewer.links import trial_list_url

    out = build_report(result, tmp_path, link=partial(trial_list_url, VIEWER))
    external = [ref for _, ref in _parse(out).refs if urlparse(ref).scheme]
    assert len(external) == len(result["cells"])
    assert all(ref.startswith(VIEWER + "/?") for ref in external)
    queries = [{k: v[0] for k, v in parse_qs(urlparse(ref).query).items()} for ref in external]
    want = [{"world": c["world"], "attack": c["attack"], "rate": str(c["rate"]), "defence": c["defence"],
             "brain": c["brain"]} for c in result["cells"]]
    assert sorted(map(sorted, map(dict.items, queries))) == sorted(map(sorted, map(dict.items, want)))


def test_result_text_is_escaped(tmp_path):
    result = fabricate("scenario2")
    result["brains"] = ['scripted"><b>x</b>']
    result["cells"][0]["cell"] = "<i>w</i>"
    result["improvement"]["pairs"][0]["baseline"] = "<i>w</i>"
    text = build_report(result, tmp_path).read_text(encoding="utf-8")
    for raw in (EVIL, "<fabricated>", "<i>w</i>", '"><b>x</b>', "<x>"):
        assert raw not in text
    assert "&lt;script&gt;alert(&quot;x&quot;)&lt;/script&gt;" in text  # the failed trial's reason, escaped
    assert "scenario2 &lt;fabricated&gt;" in text


def test_header_names_the_brain_and_disclaims_gpt4o(built):
    text = built["scenario1"].read_text(encoding="utf-8")
    assert "brain: scripted (offline pilot, not GPT-4o)" in text
    assert "Not a reproduction of the paper" in text
    for section in ("cells", "figures", "improvement", "alpha-beta", "paper", "failed"):
        assert f'id="{section}"' in text
    assert "skip-zero-baseline" in text  # the zero-baseline rule is named


def test_fig6_bars_axes_and_na(tmp_path):
    fig = F.fig6_grid(fabricate("scenario1"), tmp_path)
    # 10 panels as in the paper; 4 worlds x 2 arms each, one cell's tokens is None -> n/a
    assert (fig.axes, fig.bars, fig.na) == (10, 79, 1)


def test_fig7_bars_and_no_attack_group(tmp_path):
    fig = F.fig7_grid(fabricate("scenario2"), tmp_path)
    # precision/recall/f1: 2 attacks x 2 arms; moer/tokens/response time add the no-attack baseline bar
    assert (fig.axes, fig.bars, fig.na) == (6, 3 * 4 + 3 * 5, 0)


def test_grouping_follows_the_varying_axes():
    assert F.sensitivity_axes(fabricate("sensitivity")["cells"]) == ["retries", "timeout_s"]
    assert F.sensitivity_axes(fabricate("scenario2")["cells"]) == ["rate"]
    assert F.sensitivity_axes(fabricate("scenario1")["cells"]) == []
    assert F.fig6_grid(fabricate("scenario2"), Path("/nonexistent")) is None
    assert F.fig7_grid(fabricate("scenario1"), Path("/nonexistent")) is None


def _all_none(kind: str) -> dict:
    """A fabricated result whose every metric, CI, improvement and alpha/beta value is None."""
    result = copy.deepcopy(fabricate(kind))
    for c in result["cells"]:
        for k in list(c):
            if k in F.LABELS or k.endswith("_ci"):
                c[k] = None
    result["improvement"] = {"rule": "skip-zero-baseline", "rule_text": "", "pairs": [],
                             "by_defence": {"paper": {"W": {}, "W_perf": None, "W_sec": None, "GI": None}}}
    result["alpha_beta"] = [{"alpha": 0.6, "beta": 0.3, "moer": {c["cell"]: None for c in result["cells"]}}]
    return result


@pytest.mark.parametrize("kind", sorted(EXPECTED_FIGURES))
def test_all_none_metrics_do_not_crash(kind, tmp_path):
    out = build_report(_all_none(kind), tmp_path)
    assert "n/a" in out.read_text(encoding="utf-8")


def test_none_bars_are_annotated_not_drawn(tmp_path):
    fig = F.fig6_grid(_all_none("scenario1"), tmp_path)
    assert (fig.bars, fig.na) == (0, 80)
    fig = F.sensitivity(_all_none("sensitivity"), "retries", tmp_path)
    assert fig.na == 10  # MOER only (every metric None): 5 points x 2 lines


def test_empty_and_minimal_results(tmp_path):
    out = build_report({"name": "empty", "cells": [], "trials": []}, tmp_path / "e")
    assert "No axis of this result supports a figure" in out.read_text(encoding="utf-8")
    one = fabricate("scenario1")
    one["cells"], one["improvement"], one["alpha_beta"] = one["cells"][:1], {}, []
    assert make_figures(one, tmp_path / "m" / "figures") == []
    build_report(one, tmp_path / "m")


def test_beside_the_paper_tables():
    rows = comparison_rows(fabricate("scenario1"))
    # per world: no attack 4 metrics x 2 arms + OMI 6 metrics x 2 arms = 20; x 4 worlds; + the GI row
    assert len(rows) == 81
    assert sum(bool(r.get("failure_zero")) for r in rows) == 9
    gi = [r for r in rows if r["metric"] == "GI"]
    assert gi[0]["paper"] == 3.25 and gi[0]["ours"] == pytest.approx(0.895)
    s2 = comparison_rows(fabricate("scenario2"))
    assert {r["paper"] for r in s2 if r["metric"] == "GI"} == {0.308}
    assert len(s2) == 2 + 2 * 2 * 6 + 1  # no-attack moer+rt, attacks x arms x six metrics, GI
    t5 = table5_rows(fabricate("scenario2"))
    assert [r["label"] for r in t5] == ["OMI + No Defence", "OMI + Defence Applied", "GHI + No Defence",
                                        "GHI + Defence Applied"]
    assert all(len(r["grid"]) == 9 and all(o is not None for o, _ in r["grid"].values()) for r in t5)
    assert t5[0]["grid"][(0.6, 0.3)][1] == 0.22


def test_report_from_a_real_tiny_sweep(tmp_path):
    """Two worlds x no attack/OMI x none/paper, one 3-step trial a cell, with the scripted brain."""
    from navguard.experiments import results, runner
    from navguard.experiments import spec as spec_mod
    from navguard.store.db import Store

    spec = spec_mod.SweepSpec.model_validate({"name": "tiny", "trials": 1, "grid": [
        {"worlds": ["free", "static"], "threats": [["none", 0.0], ["omi", 0.5]], "defences": ["none", "paper"],
         "max_steps": [3]}]})
    db = f"sqlite:///{tmp_path / 'tiny.db'}"
    runner.run_sweep(spec.tasks(), db, workers=1)
    store = Store(db)
    try:
        result = results.build_result(results.load_records(store), name="tiny")
    finally:
        store.close()
    out = build_report(result, tmp_path / "report")
    assert {p.name for p in (tmp_path / "report" / "figures").iterdir()} == {"fig6.png", "fig6.svg"}
    doc = _parse(out)
    for _, ref in doc.refs:
        assert ref[1:] in doc.ids if ref.startswith("#") else (tmp_path / "report" / ref).is_file()
    assert "brain: scripted (offline pilot, not GPT-4o)" in out.read_text(encoding="utf-8")


def test_cross_modal_attacks_get_a_per_kind_figure_with_every_stack(tmp_path):
    import random

    from report_data import _cell

    rng = random.Random(0)
    cells = []
    for attack, rate in (("none", 0.0), ("omi", 0.5), ("camera_spoof", 0.5), ("state_poison", 0.5)):
        for defence in ("none", "paper", "full"):
            c = _cell(rng, "mixed", attack, rate, defence)
            c["validator"] = {"none": "paper", "paper": "paper", "full": "corridor"}[defence]
            cells.append(c)
    result = {"name": "beyond", "alpha": 0.6, "beta": 0.3, "brains": ["scripted"], "cells": cells, "trials": [],
              "improvement": {}, "alpha_beta": []}
    build_report(result, tmp_path / "r")
    assert (tmp_path / "r" / "figures" / "attacks.png").is_file()
    svg = (tmp_path / "r" / "figures" / "attacks.svg").read_text(encoding="utf-8")
    assert "full" in svg and "paper" in svg  # all three stacks are in the legend
