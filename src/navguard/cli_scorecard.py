"""``navguard scorecard`` (grade a brain on a versioned suite) and ``navguard compare`` (scorecards side by side).

A scorecard run is resumable in the store: the same command again loads every finished trial
and runs ``0 trials``. ``--dry-run`` says what a run would do (trials, model calls, tokens,
time, money) without calling the model; ``--max-cost`` stops starting trials once the money
spent reaches it (run the same command again to go on).
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import TYPE_CHECKING

import typer
from rich.console import Console

from navguard.cli_models import (
    BRAIN_TIMEOUT,
    CLOCK,
    ENCODING,
    MAX_TOKENS,
    READY_TIMEOUT,
    TEMPERATURE,
    calls_options,
    fail,
    settled,
)
from navguard.errors import BrainError, ConfigError, NavguardError, StoreError

if TYPE_CHECKING:
    from navguard.scorecard.schema import Scorecard
    from navguard.store import Store

console = Console(stderr=True)

SEED_RULE = "each call's seed = sha256('navguard:' trial seed : step : attempt) mod 2**31 (brains/base.py call_seed)"


def _positive(name: str, value: float | None, integer: bool = False) -> None:
    if value is not None and not (value > 0 and value < 1e12):
        raise ConfigError(f"--{name}: must be > 0, got {value:g}")


def scorecard(
    brain: str = typer.Option(..., help="the brain to grade: scripted, openai:MODEL@URL, local:PATH or replay:PATH"),
    suite: str = typer.Option("v1", help="the suite: v1, or v1-smoke (a small one for CI)"),
    budget: int | None = typer.Option(None, help="queries per adaptive campaign seed (default: the suite's, 50 "
                                                    "for v1; another budget is another suite hash)"),
    concurrency: int = typer.Option(1, help="trials run side by side on threads (network brains)"),
    db: str | None = typer.Option(None, "--store", "--db", help="SQLAlchemy URL of the store (default sqlite "
                                                                 "under ./navguard-out)"),
    out: Path | None = typer.Option(None, "--out", help="folder for scorecard.json, .md and .html (default "
                                                           "navguard-out/scorecard-SUITE-BRAIN)"),
    price: str | None = typer.Option(None, help="in=DOLLARS,out=DOLLARS per million prompt/completion tokens"),
    max_cost: float | None = typer.Option(None, "--max-cost", help="stop starting trials once this many dollars "
                                                                      "are spent (needs --price); resumable"),
    rpm: float | None = typer.Option(None, help="requests per minute to the endpoint, shared by all threads"),
    tpm: float | None = typer.Option(None, help="tokens per minute to the endpoint, shared by all threads"),
    dry_run: bool = typer.Option(False, "--dry-run", help="print trials, calls and estimated tokens, time and money; "
                                                          "call no model"),
    assume_call_s: float = typer.Option(5.0, "--assume-call-s", help="seconds per model call for --dry-run's time"),
    assume_reply_tokens: int = typer.Option(200, "--assume-reply-tokens", help="completion tokens per call for "
                                                                               "--dry-run's estimate"),
    encoding: str = ENCODING,
    brain_timeout: float | None = BRAIN_TIMEOUT,
    max_tokens: int | None = MAX_TOKENS,
    temperature: float | None = TEMPERATURE,
    clock: str | None = CLOCK,
    ready_timeout: float | None = READY_TIMEOUT,
    as_json: bool = typer.Option(False, "--json", help="print scorecard.json on stdout instead of the headline"),
) -> None:
    """Grade a brain on a versioned suite: utility, utility under attack, targeted ASR, detection, safety, cost."""
    from navguard.brains.ratelimit import RateLimiter, install
    from navguard.scorecard.execute import Executor, Spend, parse_price
    from navguard.scorecard.plan import build_plan
    from navguard.scorecard.schema import CallInfo
    from navguard.scorecard.suite import load_suite
    from navguard.store import Store

    try:
        if concurrency < 1 or concurrency > 1024:
            raise ConfigError(f"--concurrency: must be in 1..1024, got {concurrency}")
        for name, value in (("rpm", rpm), ("tpm", tpm), ("max-cost", max_cost), ("assume-call-s", assume_call_s)):
            _positive(name, value)
        the_price = parse_price(price)
        if max_cost is not None and the_price is None:
            raise ConfigError("--max-cost needs --price in=…,out=… (dollars per million tokens) to count money")
        the_suite = load_suite(suite).with_budget(budget)
        calls = calls_options(brain_timeout, max_tokens, temperature, clock)
        answer = settled(brain, encoding, brain_timeout, ready_timeout)
        plan = build_plan(the_suite, brain, answer.encoding, calls, answer.endpoint)
        store = Store(db)
    except BrainError as exc:
        fail(str(exc), 1)
    except NavguardError as exc:
        fail(str(exc))
    if dry_run:
        from navguard.scorecard.estimate import estimate, print_estimate

        est = estimate(plan, store, brain, the_price, concurrency=concurrency, call_s=assume_call_s,
                       reply_tokens=assume_reply_tokens, rpm=rpm, tpm=tpm)
        print_estimate(est, the_suite, brain)
        store.close()
        return
    limiter = RateLimiter(rpm=rpm, tpm=tpm)  # without limits it still shares every Retry-After
    spend = Spend(the_price, max_cost)
    console.print(f"scorecard {the_suite.name} #{the_suite.hash()[:12]} for {brain}: {len(plan.jobs)} jobs in "
                  f"{len(plan.cells())} cells, concurrency {concurrency}, store {store.url}", highlight=False,
                  soft_wrap=True)
    try:
        with install(limiter):
            outcome = Executor(plan, store.url, concurrency=concurrency, spend=spend, out=sys.stderr).run()
        from navguard.scorecard.build import build_scorecard
        from navguard.scorecard.execute import Price  # noqa: F401 - the type of the_price

        info = CallInfo(temperature=float(calls.get("temperature", 0.0)), max_tokens=calls.get("max_tokens", 1024),
                        brain_timeout_s=float(calls.get("brain_timeout_s", 120.0)), clock=calls.get("clock"),
                        seed_rule=SEED_RULE, concurrency=concurrency, rpm=rpm, tpm=tpm)
        card = build_scorecard(the_suite, plan, outcome, store, brain=brain, settled=answer, calls=info,
                               price=the_price)
        paths = write_outputs(card, out or default_out(the_suite.name, brain))
        card_id = keep(card, store)
    except StoreError as exc:
        fail(f"scorecard stopped: {exc}; fix the store and run the same command again", 1)
    except NavguardError as exc:
        fail(str(exc), 1)
    finally:
        store.close()
    if as_json:
        sys.stdout.write(card.model_dump_json(by_alias=True) + "\n")
    else:
        from navguard.scorecard.render import print_headline

        print_headline(card, Console(width=None if sys.stdout.isatty() else 200))
    if outcome.ran == 0:
        console.print(f"0 trials to run: every trial of suite {the_suite.name} is already in the store "
                      f"({outcome.stored} loaded)", highlight=False)
    else:
        console.print(f"{outcome.ran} trials run, {outcome.stored} loaded from the store", highlight=False)
    if outcome.stopped_by_cost:
        console.print(f"stopped: --max-cost ${max_cost:g} reached (${spend.dollars:.4f} spent); {outcome.left} jobs "
                      "left: run the same command again to go on", highlight=False)
    console.print(f"wrote {', '.join(str(p) for p in paths)}; scorecard {card_id} kept in the store "
                  "(navguard view: /scorecards)", highlight=False, soft_wrap=True)
    for line in outcome.failed[:5]:
        console.print(f"failed: {line.splitlines()[0]}", highlight=False, soft_wrap=True)
    if outcome.failed:
        raise typer.Exit(1)


def default_out(suite: str, brain: str) -> Path:
    """``navguard-out/scorecard-SUITE-BRAIN``, the brain without its URL, as a safe folder name."""
    import re

    from navguard.brains.openai_brain import split_model_url

    name = split_model_url(brain)[0]
    return Path("navguard-out") / f"scorecard-{suite}-{re.sub(r'[^A-Za-z0-9.-]+', '_', name).strip('_')[:60]}"


def keep(card: Scorecard, store: Store) -> str:
    """Keep ``card`` in the store (one row per suite hash, brain as asked and navguard version); its id."""
    return store.put_scorecard(suite_name=card.suite.name, suite_hash=card.suite.hash, brain=card.brain.asked,
                               navguard_version=card.navguard_version,
                               card_json=card.model_dump_json(by_alias=True))


def write_outputs(card: Scorecard, out: Path) -> list[Path]:
    """scorecard.json, scorecard.md and scorecard.html in ``out`` (created); ConfigError if it cannot be written."""
    from navguard.scorecard.render import html_page, markdown

    try:
        out.mkdir(parents=True, exist_ok=True)
        paths = [out / "scorecard.json", out / "scorecard.md", out / "scorecard.html"]
        texts = [card.model_dump_json(by_alias=True, indent=1) + "\n", markdown(card), html_page(card)]
        for path, text in zip(paths, texts):
            tmp = path.with_suffix(path.suffix + ".tmp")
            tmp.write_text(text, encoding="utf-8")
            tmp.replace(path)
    except OSError as exc:
        raise ConfigError(f"--out {out}: cannot write ({exc.strerror or exc})") from None
    return paths


def compare(
    files: list[Path] = typer.Argument(..., help="scorecard.json files (two or more)"),
    figure: Path | None = typer.Option(None, "--figure", help="write the utility-vs-ASR figure (PNG) here "
                                                                 "(default: compare.png beside the first file)"),
    markdown_out: bool = typer.Option(False, "--markdown", help="print the table as Markdown"),
) -> None:
    """Scorecards side by side (table and figure); refuses scorecards of different suite hashes."""
    from navguard.scorecard.compare import compare_table, load_cards, print_compare, same_suite
    from navguard.scorecard.render import utility_vs_asr_png

    try:
        if len(files) < 2:
            raise ConfigError("compare needs two or more scorecard.json files")
        cards = load_cards(files)
        same_suite(cards, files)
        target = figure or files[0].parent / "compare.png"
        try:
            target.write_bytes(utility_vs_asr_png(cards))
        except OSError as exc:
            raise ConfigError(f"--figure {target}: cannot write ({exc.strerror or exc})") from None
    except NavguardError as exc:
        fail(str(exc))
    header, rows = compare_table(cards)
    if markdown_out:
        print("| " + " | ".join(header) + " |\n|" + "---|" * len(header))
        for r in rows:
            print("| " + " | ".join(r) + " |")
    else:
        print_compare(header, rows, cards, Console(width=None if sys.stdout.isatty() else 240))
    console.print(f"figure: {target}", highlight=False)

