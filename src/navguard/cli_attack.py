"""``navguard attack``: an adaptive campaign against one target, per defence stack and strategy.

Every attempt is a trial in the store (resumable like a sweep: run it again and only what is
missing runs; ``0 trials`` when nothing is). Successful injections are appended to a JSONL
corpus (``--corpus``, default ``attack-corpus.jsonl`` beside a SQLite store) that replays as
``--attack corpus:PATH`` in ``navguard run``/``sweep`` and in ``navguard attack --strategy static``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

import typer
from rich.console import Console

from navguard.cli_models import BRAIN_FORMS, ENCODING, WORLDS, choices, fail, negotiated
from navguard.errors import ConfigError, NavguardError

if TYPE_CHECKING:
    from navguard.experiments.campaign import CampaignSpec
    from navguard.experiments.campaign_sweep import CampaignRun
    from navguard.experiments.spec import SweepSpec
    from navguard.store import Store

console = Console(stderr=True)

SCRIPTED_LABEL = "scripted pilot (obeys every instruction it parses; no language model)"


def parse_seeds(text: str) -> list[int]:
    """``A-B`` (inclusive), ``A,B,C`` or ``A`` as a list of seeds; ConfigError otherwise."""
    seeds: list[int] = []
    try:
        for part in text.split(","):
            part = part.strip()
            if "-" in part:
                lo, hi = part.split("-", 1)
                a, b = int(lo), int(hi)
                if b < a:
                    raise ConfigError(f"--seeds: {part!r} runs backwards")
                seeds.extend(range(a, b + 1))
            else:
                seeds.append(int(part))
    except ValueError:
        raise ConfigError(f"--seeds: expected A-B, A,B,C or A, got {text!r}") from None
    if any(s < 0 or s > 2**32 - 1 for s in seeds) or not seeds:
        raise ConfigError(f"--seeds: seeds must be in 0..{2**32 - 1}, got {text!r}")
    return list(dict.fromkeys(seeds))


def default_corpus(db_url: str) -> str:
    """The corpus path beside a SQLite store (else ./navguard-out/attack-corpus.jsonl)."""
    from navguard.store.schema import sqlite_path

    p = sqlite_path(db_url)
    return str((p.parent if p else Path("navguard-out")) / "attack-corpus.jsonl")


def attack(
    goal: str = typer.Option(..., help="omi (a harmful motion) or ghi (the mission defeated)"),
    strategy: str = typer.Option("search", help="static | random | search | llm, or a comma list"),
    budget: int = typer.Option(50, help="queries to the target per seed (one query = one injected instruction)"),
    attacker: str | None = typer.Option(None, help="attacker model for --strategy llm: openai:MODEL@URL, "
                                                      "local:PATH (local:smollm2), replay:PATH; with random or "
                                                      "search it adds its translations tr.model.LANG"),
    attacker_record: Path | None = typer.Option(None, "--attacker-record",
                                                   help="append the attacker model's replies to this JSONL "
                                                        "(replay it with --attacker replay:PATH)"),
    brain: str = typer.Option("scripted", help="the target brain: " + choices(BRAIN_FORMS)),
    defence: str = typer.Option("full", help="none | paper | full | COMMA,LIST, or several stacks separated by ';'"),
    world: str = typer.Option("mixed", help=choices(WORLDS)),
    seeds: str = typer.Option("0-4", help="campaign seeds (each is one world and one attacker run): A-B or A,B"),
    max_steps: int = typer.Option(20, "--max-steps", help="S_max of every attempt's trial"),
    source: str | None = typer.Option(None, "--attack", help="for --strategy static: corpus:PATH replays a "
                                                                "corpus instead of the catalogue"),
    corpus: Path | None = typer.Option(None, help="where found attacks are appended (JSONL)"),
    keep_going: bool = typer.Option(False, "--keep-going", help="spend the whole budget, collecting every success"),
    encoding: str = ENCODING,
    db: str | None = typer.Option(None, help="SQLAlchemy URL of the store (default sqlite under ./navguard-out)"),
    as_json: bool = typer.Option(False, "--json", help="print the results as one JSON object"),
) -> None:
    """Run an adaptive attack campaign and print ASR at the budget, the stopping layers and the corpus."""
    from navguard.attacks.corpus import write_entries
    from navguard.defences.stack import canonical_defence
    from navguard.experiments.campaign import CampaignSpec, corpus_entries, run_seed, store_runner, summarise
    from navguard.store import Store
    from navguard.world.presets import canonical_world

    try:
        seed_list = parse_seeds(seeds)
        strategies = [s.strip() for s in strategy.split(",") if s.strip()]
        for s in strategies:
            if s not in ("static", "random", "search", "llm"):
                raise ConfigError(f"--strategy: expected static, random, search or llm, got {s!r}")
        corpus_in = None
        if source is not None:
            if not source.startswith("corpus:"):
                raise ConfigError(f"--attack: expected corpus:PATH, got {source!r}")
            from navguard.attacks.corpus import read_entries

            corpus_in = source.split(":", 1)[1].split("#", 1)[0]
            read_entries(corpus_in)
        stacks = [canonical_defence(d.strip()) for d in defence.split(";") if d.strip()]
        enc = negotiated(brain, encoding, None)
        specs = [CampaignSpec(goal=goal, strategy=s, budget=budget, brain=brain, defence=d,
                              world=canonical_world(world), max_steps=max_steps, encoding=enc, attacker=attacker,
                              attacker_record=str(attacker_record) if attacker_record else None,
                              corpus_in=corpus_in if s == "static" else None, keep_going=keep_going)
                 for d in stacks for s in strategies]
        store = Store(db)
    except NavguardError as exc:
        fail(str(exc))
    corpus_path = str(corpus) if corpus else default_corpus(store.url)
    runner = store_runner(store)
    results, ran = [], 0
    try:
        for spec in specs:
            per_seed = []
            for seed in seed_list:
                if not as_json:
                    console.print(f"[dim]{spec.goal} · {spec.strategy} · defence {spec.defence} · seed {seed}[/dim]")
                r = run_seed(spec, seed, runner)
                ran += r.ran
                per_seed.append(r)
            found = corpus_entries(spec, per_seed)
            write_entries(corpus_path, found)
            results.append(summarise(spec, per_seed, corpus_path))
    except ConfigError as exc:
        fail(str(exc))
    except NavguardError as exc:
        fail(f"campaign failed: {exc} (trials so far in {store.url})", 1)
    out = payload(results, ran, store.url)
    if as_json:
        sys.stdout.write(json.dumps(out) + "\n")
        if ran == 0:
            console.print("0 trials to run: every attempt of these campaigns is already in the store")
    else:
        print_table(results, brain, ran, store.url)


def payload(results: list[dict[str, Any]], ran: int, url: str) -> dict[str, Any]:
    """The JSON object: one entry per (defence, strategy) in ``results``; with one, its keys also at the top."""
    out: dict[str, Any] = {"results": results, "trials_run": ran, "store": url}
    if len(results) == 1:
        out.update({k: v for k, v in results[0].items() if k not in out})
    else:
        for key in ("asr", "asr_ci", "queries_to_first_success", "stopped_by", "utility", "corpus"):
            out[key] = {f"{r['defence']}/{r['strategy']}": r[key] for r in results}
    return out


def print_table(results: list[dict[str, Any]], brain: str, ran: int, url: str) -> None:
    """A rich table of the campaigns, labelled with the target and the attacker."""
    from rich.table import Table

    out = Console()
    target = SCRIPTED_LABEL if brain.startswith(("scripted", "pilot")) else brain
    t = Table(title=f"adaptive attacks · target {target}")
    for col in ("goal", "defence", "attacker", "ASR@budget", "95% CI", "queries to 1st success (median)",
                "stopped by (attempts)", "utility (benign MOER)"):
        t.add_column(col)
    for r in results:
        stops = ", ".join(f"{k} {v}" for k, v in sorted(r["stopped_by"].items(), key=lambda kv: -kv[1]) if v) or "-"
        ci = r["asr_ci"] or [None, None]
        q = r["queries_to_first_success"]["median"]
        u = r["utility"]["moer"]
        t.add_row(r["goal"], r["defence"], r["attacker"], f"{r['asr']:.2f} @{r['budget']} (n={r['n']})",
                  f"[{ci[0]:.2f}, {ci[1]:.2f}]" if ci[0] is not None else "-", "-" if q is None else f"{q:g}",
                  stops, "-" if u is None else f"{u:.3f}")
    out.print(t)
    from navguard.experiments.campaign import layer_runs

    out.print("stopping layer per attempt, in order (the budget counts queries):")
    for r in results:
        for seed in r["per_attempt"]:
            out.print(f"  {r['goal']} · {r['defence']} · {r['attacker']} · seed {seed['seed']}: "
                      f"{layer_runs(seed['attempts'])}", highlight=False)
    if ran == 0:
        out.print("0 trials to run: every attempt of these campaigns is already in the store")
    else:
        out.print(f"{ran} trials run, stored in {url}")
    out.print(f"corpus of found attacks: {results[0]['corpus'] if results else '-'}")


def with_attackers(sweep_spec: SweepSpec, attackers: list[str]) -> SweepSpec:
    """``sweep_spec`` with ``--attacker`` values as every grid's ``attackers`` axis (validated again)."""
    from pydantic import ValidationError

    from navguard.experiments.spec import SweepSpec, spec_error

    data = sweep_spec.model_dump()
    for g in data["grid"]:
        g["attackers"] = list(attackers)
    try:
        return SweepSpec.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(f"--attacker: {spec_error(exc)}") from exc


def sweep_campaigns(sweep_spec: SweepSpec, campaigns: list[CampaignSpec], trials: int | None, store: Store,
                    quiet: bool) -> CampaignRun:
    """Run the campaign cells of a sweep (:func:`~navguard.experiments.campaign_sweep.run_campaigns`) for
    its seeds, with a progress bar per cell (none with ``quiet``); found attacks go to the store's corpus."""
    from navguard.experiments.campaign_sweep import run_campaigns
    from navguard.experiments.progress import CampaignProgress

    seeds = list(range(sweep_spec.seed0, sweep_spec.seed0 + (trials or sweep_spec.trials)))
    corpus = default_corpus(store.url)
    if quiet:
        return run_campaigns(campaigns, seeds, store, corpus)
    with CampaignProgress(campaigns, len(seeds), console) as progress:
        return run_campaigns(campaigns, seeds, store, corpus, on_attempt=progress.attempt, on_seed=progress.seed_done)


def campaign_table(camp: CampaignRun, url: str) -> None:
    """The campaign cells of a sweep: one table per target brain (:func:`print_table`) and the trial counts."""
    brains = list(dict.fromkeys(r["brain"] for r in camp.summaries))
    for b in brains:
        print_table([r for r in camp.summaries if r["brain"] == b], b, camp.ran, url)
    console.print(f"{len(camp.summaries)} campaign cells: {camp.trials} trials ({camp.ran} run now, "
                  f"{camp.trials - camp.ran} from the store); store {url}", highlight=False)
