"""The sweep report in a real browser (Debian chromium driven by Playwright, as the viewer's tests):
each cells table fits the page, so ADR, precision and F1 are on screen without scrolling sideways."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from report_data import fabricate

from navguard.report.sweep_report import HEADLINE, build_report

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]
PAGE = {"width": 1280, "height": 800}
"""A laptop's browser window."""

sync_api = pytest.importorskip("playwright.sync_api", reason="playwright not installed (pip install playwright)")
pytestmark = pytest.mark.skipif(not Path(CHROMIUM).exists(),
                                reason="Debian chromium not installed (apt-get install -y chromium chromium-driver)")


@pytest.fixture(scope="module")
def browser():
    with sync_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        yield b
        b.close()


@pytest.mark.parametrize("kind", ["scenario1", "scenario2", "sensitivity"])
def test_every_cells_table_fits_the_page(browser, tmp_path, kind):
    path = build_report(fabricate(kind), tmp_path / kind, link=lambda **kw: "http://127.0.0.1:8000/#x")
    ctx = browser.new_context(viewport=PAGE)
    page = ctx.new_page()
    try:
        page.route("**/*", lambda r: r.continue_() if r.request.url.startswith("file:") else r.abort())
        page.goto(path.as_uri())
        tables = page.eval_on_selector_all(
            "table.cells", "ts => ts.map(t => ({id: t.id, scroll: t.parentElement.scrollWidth, "
            "client: t.parentElement.clientWidth, right: t.getBoundingClientRect().right}))")
        assert [t["id"] for t in tables] == ["cells-main", "cells-costs", "cells-detection"]
        for t in tables:
            assert t["scroll"] <= t["client"] and t["right"] <= PAGE["width"], t
        heads = page.eval_on_selector_all("#cells-main th", "hs => hs.map(h => [h.textContent, "
                                          "h.getBoundingClientRect().right])")
        texts = [h for h, _ in heads]
        for label in ("ADR", "Precision", "F1", "Collisions (count per trial)"):
            hit = [right for h, right in heads if h.startswith(label)]
            assert hit and hit[0] <= PAGE["width"], (label, texts)
        assert page.evaluate("document.documentElement.scrollWidth <= document.documentElement.clientWidth")
    finally:
        ctx.close()
    assert len(HEADLINE) <= 8
