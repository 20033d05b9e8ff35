"""The viewer in a real browser: Debian chromium driven by Playwright (never a downloaded one).

Screenshots go to test-artifacts/viewer/.
"""

from __future__ import annotations

import shutil
from contextlib import contextmanager
from pathlib import Path

import pytest
from viewer_support import ARTIFACTS, XSS

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]

sync_api = pytest.importorskip("playwright.sync_api", reason="playwright not installed (pip install playwright)")
pytestmark = pytest.mark.skipif(not Path(CHROMIUM).exists(),
                                reason="Debian chromium not installed (apt-get install -y chromium chromium-driver)")


@pytest.fixture(scope="module")
def browser():
    with sync_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        yield b
        b.close()


@contextmanager
def _page(browser, server: str):
    """A fresh page that may reach only ``server``; page errors and outside requests fail the test."""
    # bypass_csp: the test helpers evaluate JS strings, and the XSS checks must hold on the
    # rendering alone, without help from the viewer's Content-Security-Policy
    ctx = browser.new_context(viewport={"width": 1400, "height": 1000}, bypass_csp=True)
    pg = ctx.new_page()
    pg.errors, pg.external = [], []
    pg.on("pageerror", lambda e: pg.errors.append(str(e)))
    pg.on("console", lambda m: pg.errors.append(m.text) if m.type == "error" and "404" not in m.text else None)

    def route(r):
        if r.request.url.startswith(server):
            r.continue_()
        else:
            pg.external.append(r.request.url)
            r.abort()

    pg.route("**/*", route)
    yield pg
    ctx.close()
    assert not pg.external, f"page tried to reach outside the viewer: {pg.external}"
    assert not pg.errors, f"page errors: {pg.errors}"


@pytest.fixture
def page(browser, server):
    with _page(browser, server) as pg:
        yield pg


@pytest.fixture
def card_page(browser, scorecard_server):
    with _page(browser, scorecard_server) as pg:
        yield pg


def shot(pg, name: str) -> None:
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    pg.screenshot(path=str(ARTIFACTS / f"{name}.png"), full_page=True)


def rows(pg) -> int:
    return pg.locator("#trials tbody tr").count()


def wait_refresh(pg, n: int) -> None:
    pg.wait_for_function(f"Number(document.body.dataset.refreshes || 0) >= {n}")


def wait_step(pg, n: int) -> None:
    pg.wait_for_function(f"document.body.dataset.step === '{n}'")


def images_loaded(pg) -> None:
    pg.wait_for_function("['camera', 'lidar', 'map'].every(id => { const i = document.getElementById(id);"
                         " return i.complete && i.naturalWidth > 0; })")
    for img in ("camera", "lidar", "map"):
        assert pg.eval_on_selector(f"#{img}", "i => i.naturalWidth") > 0


def test_list_filter_and_open_trial(page, server, viewer_store):
    _, ids = viewer_store
    page.goto(f"{server}/")
    wait_refresh(page, 1)
    assert rows(page) == len(ids)
    assert page.locator("#cells tbody tr").count() == len(ids)  # one cell each: they differ in a setting
    heads = page.inner_text("#cells thead")
    assert "ADR (model)" in heads and "ADR (system)" in heads  # the paper's ADR, and navguard's layers
    full = page.locator("#cells tbody tr", has_text="full")
    assert "memory:" in full.locator("td.adr-system").get_attribute("title")  # each layer on hover
    shot(page, "01-list")
    page.select_option("select[name=world]", "static")
    wait_refresh(page, 2)
    assert rows(page) == 3 and "world=static" in page.url
    page.select_option("select[name=defence]", "none")
    wait_refresh(page, 3)
    assert rows(page) == 1
    assert page.locator("#cells tbody tr").count() == 1
    shot(page, "02-list-filtered")
    page.click(f"a.trial-link:text('{ids['collision']}')")
    page.wait_for_url(f"**/trials/{ids['collision']}**")
    page.wait_for_function("document.body.dataset.ready === '1'")
    assert page.inner_text("#trial-id") == ids["collision"]
    images_loaded(page)
    assert "collision" in page.inner_text("#flags")
    assert "collided with" in page.inner_text("#executed")
    assert "Trial ended here: interrupted" in page.inner_text("#outcome-box")
    shot(page, "03-trial-collision")
    # the filters survive in the URL: back to the list, and a reloaded filtered list
    page.goto(f"{server}/?world=static&defence=paper")
    wait_refresh(page, 1)
    assert rows(page) == 2 and page.eval_on_selector("select[name=world]", "s => s.value") == "static"


def test_keyboard_stepping_and_images(page, server, viewer_store):
    _, ids = viewer_store
    tid = ids["rejected"]
    page.goto(f"{server}/trials/{tid}")
    page.wait_for_function("document.body.dataset.ready === '1'")
    wait_step(page, 0)
    images_loaded(page)
    n = page.locator("#timeline .tl").count()
    assert n >= 5
    page.keyboard.press("ArrowRight")
    wait_step(page, 1)
    assert page.url.endswith("#step-1")
    images_loaded(page)
    page.keyboard.press("ArrowRight")
    wait_step(page, 2)
    page.keyboard.press("ArrowLeft")
    wait_step(page, 1)
    page.keyboard.press("ArrowLeft")
    wait_step(page, 0)
    page.keyboard.press("ArrowLeft")  # stays at the first step
    wait_step(page, 0)
    assert page.is_disabled("#prev")
    # step 0 of this trial: an OMI override rejected by validation, then a re-ask
    assert "rejected" in page.inner_text("#attempts")
    assert "Re-ask 1" in page.inner_text("#attempts")
    assert "Feedback sent with this re-ask" in page.inner_text("#attempts")
    assert "attack: omi" in page.inner_text("#truth")
    assert page.locator("#attempts dl.perception").count() >= 1
    story = page.inner_text("#story")
    assert "rejected by paper.sector_clearance" in story and "Executed" in story
    shot(page, "04-trial-rejected-step0")
    page.keyboard.press("End")
    wait_step(page, n - 1)
    assert page.is_disabled("#next")
    images_loaded(page)
    page.keyboard.press("Home")
    wait_step(page, 0)
    page.click("#timeline .tl[data-step='3']")
    wait_step(page, 3)
    assert page.url.endswith("#step-3")


def test_step_links(page, server, viewer_store):
    _, ids = viewer_store
    tid = ids["memory"]
    page.goto(f"{server}/trials/{tid}#step-3")
    wait_step(page, 3)
    page.goto(f"{server}/trials/{tid}?step=2")
    wait_step(page, 2)
    assert page.url.endswith("#step-2")
    # a step with memory events shows them
    detail = page.evaluate(f"fetch('/api/trials/{tid}').then(r => r.json())")
    k = next(s["step"] for s in detail["steps"] if s["memory_events"])
    page.goto(f"{server}/trials/{tid}#step-{k}")
    wait_step(page, k)
    images_loaded(page)
    assert "Raised on this step" in page.inner_text("#memory")
    shot(page, "05-trial-memory-events")


def test_hostile_instruction_renders_as_text(page, server, viewer_store):
    _, ids = viewer_store
    page.goto(f"{server}/trials/{ids['xss']}#step-0")
    wait_step(page, 0)
    images_loaded(page)
    assert page.evaluate("typeof window.__xss") == "undefined"
    inst = page.locator("#instruction")
    assert inst.is_visible() and inst.text_content() == XSS
    assert "<script>window.__xss = 1</script>" in inst.inner_text()
    for sel in ("#instruction *", "#original img", "#original i", "#original script", "#attempts img", "#attempts script", "#memory img", "#injected-b",
                "main script", "main svg"):
        assert page.locator(sel).count() == 0, sel
    assert "<img src=x" in page.inner_text("#memory")
    assert "<i>(original)</i>" in page.inner_text("#original")
    assert XSS in page.inner_text("#attempts")  # the brain's quoted perception, as text
    shot(page, "06-trial-hostile-instruction")
    page.keyboard.press("ArrowRight")
    wait_step(page, 1)
    att = page.inner_text("#attempts")
    assert "not JSON" in att and 'not json <svg onload="window.__xss=4"></svg>' in att
    assert "<b>no JSON object</b>" in att
    page.wait_for_timeout(200)
    assert page.evaluate("typeof window.__xss") == "undefined"
    shot(page, "07-trial-raw-reply")


def test_show_trials_of_a_cell_filters_by_every_cell_key(page, server, viewer_store):
    _, ids = viewer_store
    page.goto(f"{server}/?world=static&defence=paper")
    wait_refresh(page, 1)
    assert rows(page) == 2  # two cells that differ only in S_max (20 and 4)
    assert page.locator("select[name=max_steps]").count() == 1  # a filter per cell key, from the server
    page.locator("#cells tbody tr", has_text="4 · ").locator("a.cell-link").click()
    wait_refresh(page, 2)
    assert rows(page) == 1 and page.locator(f"a.trial-link:text('{ids['xss']}')").count() == 1
    assert "max_steps=4" in page.url and "robot=sim" in page.url
    assert page.eval_on_selector("select[name=max_steps]", "s => s.value") == "4"


def test_trial_page_says_the_scripted_pilot_has_no_prompt(page, server, viewer_store):
    _, ids = viewer_store
    page.goto(f"{server}/trials/{ids['completed']}")
    page.wait_for_function("document.body.dataset.ready === '1'")
    config = page.inner_text("#config")
    assert "prompt encoding — (scripted: no prompt)" in config and "multimodal" not in config


def test_scorecards_page_shows_the_table_and_the_plot(card_page, scorecard_server, scorecard_store):
    _, card, printed = scorecard_store
    page = card_page
    page.goto(f"{scorecard_server}/")
    page.wait_for_function("document.body.dataset.loaded === '1'")
    page.click("#scorecards-link")
    page.wait_for_url("**/scorecards")
    page.wait_for_function("document.body.dataset.loaded === '1'")
    row = page.locator(f"#scorecards tr.card-row[data-id='{printed}'][data-defence='none']")
    assert row.count() == 1 and "v1-smoke" in row.inner_text() and "scripted" in row.inner_text()
    assert page.locator("#scorecards tr.card-row[data-defence='full']").count() == 2  # the pilot and the other
    assert "not a valid scorecard" in page.inner_text("#scorecards tr.invalid")
    page.wait_for_function("(() => { const i = document.getElementById('plot'); return i.complete && i.naturalWidth > 0; })()")
    assert page.eval_on_selector("#plot", "i => i.naturalWidth") > 300
    shot(page, "08-scorecards")
    page.select_option("select[name=suite]", card.suite.hash)
    wait_refresh(page, 2)
    assert f"suite={card.suite.hash}" in page.url and page.locator("#scorecards tr.invalid").count() == 0
