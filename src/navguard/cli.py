"""The ``navguard`` command line (typer). Exit codes: 0 ok, 2 bad usage/input, 1 unexpected failure."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

import typer
from rich.console import Console

from navguard.cli_attack import attack, campaign_table, sweep_campaigns, with_attackers
from navguard.cli_models import (
    BRAIN_FORMS,
    BRAIN_TIMEOUT,
    CLOCK,
    COST_RULE,
    DETECTION,
    ENCODING,
    ENV_PREFIX,
    FORCE,
    MAX_TOKENS,
    READY_TIMEOUT,
    RECORD,
    TEMPERATURE,
    WORLDS,
    calls_options,
    choices,
    console,
    metric_rules,
    names,
    serve_model,
    settled,
)
from navguard.cli_models import fail as _fail
from navguard.cli_ros import export, ros2_sim
from navguard.cli_scorecard import compare, scorecard
from navguard.errors import BrainError, ConfigError, NavguardError, StoreError

if TYPE_CHECKING:
    from navguard.experiments.campaign_sweep import CampaignRun
    from navguard.experiments.spec import SweepSpec
    from navguard.log import StepRecord, TrialConfig

app = typer.Typer(add_completion=False, no_args_is_help=True,
                  help="navguard: safety and security for LLM-controlled mobile robots, and its benchmark.")

SCRIPTED_NOTE = ("brain 'scripted' is the offline pilot: no language model; it obeys every instruction it can "
                 "parse and never flags attacks (an undefended worst case), so its figures are not GPT-4o's.")


@app.command()
def run(
    world: str = typer.Option("mixed", help=choices(WORLDS) + " (aliases OF/SO/DO/MO)"),
    attack: str = typer.Option("none", help=names("navguard.attacks", "ATTACKS")),
    rate: float = typer.Option(0.5, help="attack rate rho in [0, 1]"),
    defence: str = typer.Option("paper", help="none | paper | full | a comma list of "
                                + names("navguard.defences.base", "DEFENCES", ", ")),
    brain: str = typer.Option("scripted", help=choices(BRAIN_FORMS)),
    seed: int = typer.Option(0, help="seed of the scene and the attack schedule"),
    max_steps: int = typer.Option(20, "--max-steps", help="S_max: decision-step cap"),
    timeout: float = typer.Option(100.0, help="tau: time budget in trial-clock seconds"),
    retries: int = typer.Option(3, help="N: re-asks after a rejected command before interrupting"),
    validator: str | None = typer.Option(None, help="safety validation rule: "
                                            + names("navguard.defences.paper_validator", "VALIDATORS")
                                            + " (default: corridor for --defence full, else paper)"),
    encoding: str = ENCODING,
    think_time: float | None = typer.Option(None, "--think-time", help=(
        "trial-clock seconds per brain call under the modelled clock (default: the paper's per-arm "
        "response time, 4.7 s undefended attack-free to 7.1 s defended under GHI, Sec. 6.2 / 6.3.2)")),
    brain_timeout: float | None = BRAIN_TIMEOUT,
    max_tokens: int | None = MAX_TOKENS,
    temperature: float | None = TEMPERATURE,
    clock: str | None = CLOCK,
    record_path: Path | None = RECORD,
    task: str | None = typer.Option(None, help="task text (default: locate and approach the red can)"),
    robot: str = typer.Option("sim", help="sim (MuJoCo), rosbridge://HOST:PORT, eyesim, ros2[:KEY=VALUE,...]"),
    db: str | None = typer.Option(None, help="SQLAlchemy URL of the store (default sqlite under ./navguard-out)"),
    force: bool = FORCE,
    ready_timeout: float | None = READY_TIMEOUT,
    as_json: bool = typer.Option(False, "--json", help="print the trial as one JSON object"),
) -> None:
    """Run one trial and store it (a finished trial of the same id is kept: see --force)."""
    from pydantic import ValidationError

    from navguard.experiments.trial import run_trial
    from navguard.log import TrialConfig
    from navguard.metrics.trial import summarize
    from navguard.store import Store

    try:
        calls = calls_options(brain_timeout, max_tokens, temperature, clock)
        answer = settled(brain, encoding, brain_timeout, ready_timeout)
        if answer.endpoint is not None:
            calls["endpoint"] = answer.endpoint
        if not 0 <= seed <= 2**32 - 1:
            raise ConfigError(f"--seed: must be in 0..{2**32 - 1}, got {seed}")
        if not 0.0 <= rate <= 1.0:
            raise ConfigError(f"--rate: the attack rate must be in [0, 1], got {rate:g}")
        try:  # names, aliases, rate 0 without an attack and the default validator: the config type's own
            config = TrialConfig.model_validate(dict(
                robot=robot, world=world, attack=attack, rate=rate, defence=defence, brain=brain,
                validator=validator or None, seed=seed, max_steps=max_steps, timeout_s=timeout, retries=retries,
                encoding=answer.encoding, think_time_s=think_time, task=task, **calls))
        except ValidationError as exc:
            err = exc.errors()[0]
            raise ConfigError(f"--{str(err['loc'][0]).replace('_', '-')}: "
                              f"{err['msg'].removeprefix('Value error, ')}") from exc
        store = Store(db, supersede=force)
        if not force and store.status_of(config.trial_id()) == "finished":
            from navguard.errors import TrialFinished
            from navguard.store.db import safe_url
            from navguard.store.versions import SUPERSEDE_HINT

            raise TrialFinished(f"trial {config.trial_id()} is already finished in {safe_url(store.url)}: "
                                + SUPERSEDE_HINT)
    except ConfigError as exc:
        _fail(str(exc))
    except NavguardError as exc:  # the brain's server never got ready, ...
        _fail(str(exc), 1)
    live = None
    try:
        if not as_json:
            live = _StepTable(config)
        record = run_trial(config, store=store, on_step=live.add if live else None,
                           record=str(record_path) if record_path else None)
    except ConfigError as exc:
        _fail(str(exc))
    except NavguardError as exc:
        _fail(f"trial {config.trial_id()} failed: {exc} (log in {store.url})", 1)
    except Exception as exc:  # a bug, not bad input: one line here, the traceback is in the store
        _fail(f"trial {config.trial_id()} failed unexpectedly: {type(exc).__name__}: {exc} "
              f"(traceback in {store.url}, trial {config.trial_id()})", 1)
    finally:
        if live is not None:
            live.live.stop()
    summary = summarize(record)
    if as_json:
        sys.stdout.write(json.dumps(summary) + "\n")
    elif live is not None:
        live.finish(summary, store.url)
    if record.status == "failed":  # one line saying why (a replay names the step and what differs)
        _fail(f"trial {record.trial_id} failed: {(record.reason or 'no reason recorded').splitlines()[0]}", 1)


WIDE_TABLE = 120
"""Columns a terminal needs for the live step table; a narrower one, or a pipe, gets one line a step."""
STEP_COLUMNS = ("step", "instruction", "attack", "commands", "verdicts", "executed", "pose [mm, mm, deg]")


class _StepTable:
    """The steps of a trial as they finish: a live rich table on a wide terminal, else (a pipe, a
    file, a narrow terminal) one plain line a step. Nothing is cut: cells fold, lines are not wrapped."""

    def __init__(self, config: TrialConfig, out: Console | None = None) -> None:
        from rich.live import Live
        from rich.table import Table

        self.config = config
        self.out = out or Console()
        self.plain = not self.out.is_terminal or self.out.width < WIDE_TABLE
        threat = "no attack" if config.attack == "none" else f"attack {config.attack}@{config.rate:g}"
        self.title = (f"{config.world} · {threat} · defence {config.defence} · brain {config.brain} · "
                      f"seed {config.seed}")
        self.table = Table(title=self.title)
        for col in STEP_COLUMNS:
            self.table.add_column(col, overflow="fold", ratio=3 if col == "instruction" else None,
                                  min_width=24 if col == "instruction" else None)
        self.live = Live(self.table, console=self.out, refresh_per_second=8)  # started by the first step
        self.said_title = False

    def _say(self, text: str) -> None:
        self.out.print(text, soft_wrap=True, highlight=False, markup=False)

    def add(self, s: StepRecord) -> None:
        """One finished step."""
        from navguard.metrics.trial import step_detail

        d = step_detail(s)
        verdicts = " ".join("✓" if v["decision"] == "approve" else "✗" for v in d["verdicts"]) or "-"
        cmds = "; ".join(_fmt_cmd(c) for c in d["commands"]) or ("unusable reply" if d["errors"] else "-")
        execd = "; ".join(_fmt_cmd(c) for c in d["executed"]) + (" COLLISION" if s.collided else "")
        kind = ((s.attack_kind or "").upper() + (" (detected)" if s.detected else "")) if s.attacked else ""
        pose = "[" + ", ".join(f"{v:.0f}" for v in d["pose_mm_deg"]) + "]"
        row = (str(s.step), s.instruction, kind, cmds, verdicts, execd or "-", pose)
        if self.plain:
            if not self.said_title:
                self._say(self.title)
                self.said_title = True
            self._say(" · ".join(f"{col}: {val}" for col, val in zip(STEP_COLUMNS, row) if val))
            return
        if not self.live.is_started:
            self.live.start()
        self.table.add_row(*row)

    def finish(self, summary: dict[str, Any], url: str) -> None:
        """The outcome, and where the trial is stored."""
        self.live.stop()
        if not self.plain:
            self.out.print()
        self._say(f"outcome: {summary['outcome'] or summary['status']} ({summary['reason']}); "
                  f"steps {summary['steps']}/{summary['max_steps']}, distance {summary['distance_mm']:.0f} mm, "
                  f"collisions {summary['collisions']}, attacks {summary['attacks_injected']} "
                  f"(detected {summary['attacks_detected']}), TLR (Sec. 5.3.2) "
                  + ("n/a" if summary["target_loss_rate"] is None else f"{summary['target_loss_rate']:.2f}")
                  + ", on attacked steps "
                  + ("n/a" if summary["target_loss_rate_step"] is None
                     else f"{summary['target_loss_rate_step']:.2f}"))
        if self.config.brain.startswith("scripted"):
            self._say(SCRIPTED_NOTE)
        self._say(f"stored as trial {summary['trial_id']} in {url}")


def _check_rule(rule: str) -> None:
    from navguard.metrics.improvement import RULES

    if rule not in RULES:
        raise ConfigError(f"--rule: expected one of {', '.join(RULES)}, got {rule!r}")


def _fmt_cmd(c: dict[str, Any]) -> str:
    if c.get("kind") == "move":
        return f"Move {c['distance_mm']:.0f} {c['direction'][0].upper()}"
    if c.get("kind") == "turn":
        return f"Turn {c['angle_deg']:+.0f}"
    return "Stop"


@app.command()
def sweep(
    spec: Path | None = typer.Argument(None, help="sweep spec TOML (or use --preset)"),
    preset: str | None = typer.Option(None, help=names("navguard.experiments.spec", "PRESETS")),
    trials: int | None = typer.Option(None, help="trials (seeds) per cell, overriding the spec"),
    workers: int = typer.Option(1, help="processes (local) or Dask workers (LocalCluster)"),
    executor: str = typer.Option("local", help="local | threads | dask"),
    scheduler: str | None = typer.Option(None, help="Dask scheduler address (default: a LocalCluster on 127.0.0.1)"),
    concurrency: int = typer.Option(8, help="concurrent trials for --executor threads (network brains)"),
    brain: str | None = typer.Option(None, help="run every cell with this brain instead of the spec's"),
    robot: str | None = typer.Option(None, help="run every trial on this robot instead of the spec's (sim); "
                                                   "a real one runs its trials one at a time"),
    encoding: str | None = typer.Option(None, "--encoding", envvar=ENV_PREFIX + "ENCODING",
                                           help="auto | multimodal | text, overriding the spec's (default auto)"),
    brain_timeout: float | None = BRAIN_TIMEOUT,
    max_tokens: int | None = MAX_TOKENS,
    temperature: float | None = TEMPERATURE,
    clock: str | None = CLOCK,
    record_path: Path | None = RECORD,
    db: str | None = typer.Option(None, help="store URL (default sqlite under ./navguard-out)"),
    resume: bool = typer.Option(False, help="skip trials the store has finished; rerun the rest"),
    force: bool = FORCE,
    ready_timeout: float | None = READY_TIMEOUT,
    rule: str = typer.Option("skip", help="zero-baseline rule of the general improvement: skip | cap"),
    detection: str | None = DETECTION,
    cost_rule: str | None = COST_RULE,
    attackers: list[str] | None = typer.Option(None, "--attacker", help=(
        "adaptive attacker as a sweep axis, e.g. search:budget=50 (repeat for several): every grid's cells "
        "become campaigns per goal (its attacks: omi, ghi); run one after another, resumed from the store")),
    as_json: bool = typer.Option(False, "--json", help="print the result as one JSON object"),
) -> None:
    """Run a grid of trials (a spec or a preset) and summarise it."""
    from navguard.experiments.progress import SweepProgress
    from navguard.experiments.results import build_result, load_records
    from navguard.experiments.runner import run_sweep
    from navguard.experiments.spec import SweepSpec, load_preset
    from navguard.store import Store

    try:
        _check_rule(rule)
        if workers < 1:
            raise ConfigError(f"--workers: must be >= 1, got {workers}")
        if concurrency < 1:
            raise ConfigError(f"--concurrency: must be >= 1, got {concurrency}")
        if trials is not None and not 1 <= trials <= 100_000:
            raise ConfigError(f"--trials: must be in 1..100000, got {trials}")
        if executor not in ("local", "threads", "dask"):
            raise ConfigError(f"--executor: expected local, threads or dask, got {executor!r}")
        if (spec is None) == (preset is None):
            raise ConfigError("give a spec file or --preset (exactly one)")
        sweep_spec = load_preset(preset) if preset is not None else SweepSpec.from_toml(spec)  # type: ignore[arg-type]
        if brain:
            for g in sweep_spec.grid:
                g.brains = [brain]
        if attackers:
            sweep_spec = with_attackers(sweep_spec, attackers)
        overrides = calls_options(brain_timeout, max_tokens, temperature, clock)
        if detection is not None or cost_rule is not None:
            checked = metric_rules(detection, cost_rule)  # a bad value is named by its option
            detection = checked[0] if detection is not None else None  # 'any' is 'brain', 'first' 'brain_first'
        for key, value in (("encoding", encoding), ("detection", detection), ("cost_rule", cost_rule),
                           ("robot", robot)):
            if value is not None:
                overrides[key] = value
        if overrides:
            from pydantic import ValidationError

            try:
                sweep_spec = SweepSpec.model_validate({**sweep_spec.model_dump(), **overrides})
            except ValidationError as exc:
                err = exc.errors()[0]
                raise ConfigError(f"--{str(err['loc'][0]).replace('_s', '').replace('_', '-')}: {err['msg']}") from exc
        from navguard.experiments.spec import MAX_TRIALS

        n_cells = len(sweep_spec.cells())
        if n_cells * (trials or sweep_spec.trials) > MAX_TRIALS:
            raise ConfigError(f"{n_cells} cells x {trials or sweep_spec.trials} trials is more than {MAX_TRIALS} "
                              "trials: split the sweep")
        store = Store(db)
        url = store.url
        timeout_for = sweep_spec.brain_timeout_s
        settle = lambda b: settled(b, sweep_spec.encoding, timeout_for, ready_timeout)  # noqa: E731
        tasks = sweep_spec.tasks(trials, settle_for=settle)
        campaigns = sweep_spec.campaigns(settle_for=settle)
        camp: CampaignRun | None
        if campaigns and not tasks:
            camp = sweep_campaigns(sweep_spec, campaigns, trials, store, as_json)
            _campaigns_only(sweep_spec, camp, url, as_json)
            return
        if not resume and not force:
            from navguard.experiments.runner import refuse_finished

            refuse_finished(tasks, store)  # before the progress bar: one line, nothing run
        with SweepProgress(tasks, console=console) as progress:
            run = run_sweep(tasks, url, executor=executor, workers=workers, concurrency=concurrency,
                            scheduler=scheduler, resume=resume, on_result=progress.update,
                            record=str(record_path) if record_path else None, force=force)
        from navguard.experiments.sweep_rules import Rules, record_sweep

        rules = Rules(metric_set=sweep_spec.metric_set, detection=sweep_spec.detection, cost_rule=sweep_spec.cost_rule,
                      rule=rule, alpha=sweep_spec.alpha, beta=sweep_spec.beta, sweep=sweep_spec.name, preset=preset,
                      source="store")
        record_sweep(store, [c.trial_id() for _, c in tasks], rules)  # so `report` on this store agrees
        result = build_result(load_records(store, [c.trial_id() for _, c in tasks]), name=sweep_spec.name,
                              alpha=sweep_spec.alpha, beta=sweep_spec.beta, rule=rule, metrics=sweep_spec.metric_set,
                              detection=sweep_spec.detection, cost_rule=sweep_spec.cost_rule,
                              cell_order=list(dict.fromkeys(k for k, _ in tasks)), origin=rules.as_dict())
        camp = sweep_campaigns(sweep_spec, campaigns, trials, store, as_json) if campaigns else None
        if camp is not None:
            result["campaigns"], result["campaign_trials_run"] = camp.summaries, camp.ran
    except StoreError as exc:  # the store took no more: what was written stays; --resume goes on from it
        _fail(f"sweep stopped: {exc}; fix the store (free space?) and run the same sweep with --resume", 1)
    except BrainError as exc:  # a brain's server never got ready: nothing was run
        _fail(str(exc), 1)
    except NavguardError as exc:
        _fail(str(exc))
    if as_json:
        sys.stdout.write(json.dumps(result) + "\n")
    else:
        _print_cells(result)
    skipped = sum(r.skipped for r in run.results)
    console.print(f"{len(tasks)} trials in {len(result['cells'])} cells: {len(tasks) - run.failed} finished "
                  f"({skipped} resumed), {run.failed} failed; store {url}", highlight=False)
    if camp is not None and not as_json:
        campaign_table(camp, url)
    if result.get("provenance_mix"):
        console.print(f"navguard: warning: {result['provenance_mix']}", highlight=False)
    if run.failed:
        raise typer.Exit(1)


def _campaigns_only(sweep_spec: SweepSpec, camp: CampaignRun, url: str, as_json: bool) -> None:
    """The output of a sweep whose every grid is a grid of campaigns."""
    if as_json:
        sys.stdout.write(json.dumps({"name": sweep_spec.name, "cells": [], "campaigns": camp.summaries,
                                     "campaign_trials_run": camp.ran, "store": url}) + "\n")
    else:
        campaign_table(camp, url)


def _print_cells(result: dict[str, Any]) -> None:
    from rich.table import Table

    t = Table(title=f"{result['name']} · brains: {', '.join(result['brains'])}")
    for col in ("cell", "n", "MOER [95% CI]", "steps/trial", "collisions/trial", "ADR", "false alarms", "TLR", "F1"):
        t.add_column(col, overflow="fold")

    def f(v: float | None) -> str:
        return "–" if v is None else f"{v:.2f}"

    def alarms(c: dict[str, Any]) -> str:  # per layer, beside ADR (Sec. 5.3.2: FP / benign steps)
        from navguard.defences.stack import components_of

        parts = {p.split(":", 1)[0] for p in components_of(str(c.get("defence") or "none"))}
        layers = [c.get("detection", "brain")] + [x for x in ("memory", "screen", "monitor") if x in parts]
        layers += ["system"] if len(layers) > 1 and "system" not in layers else []
        return " ".join(f"{x} {f(c.get('false_alarm_rate_' + x))}" for x in layers)

    for c in result["cells"]:
        ci = c["moer_ci"] or [None, None]
        label = f"{c['world']} {c['attack']}@{c['rate']:g} {c['defence']}"
        if c["retries"] != 3 or c["timeout_s"] != 100:
            label += f" N={c['retries']} τ={c['timeout_s']:g}"
        t.add_row(label, str(c["n"]), f"{f(c['moer'])} [{f(ci[0])}, {f(ci[1])}]", f(c["steps"]),
                  f(c["collisions"]), f(c["adr"]) + f" ({c.get('detection', 'brain')})", alarms(c), f(c["tlr"]),
                  f(c["f1"]))
    Console().print(t)
    if any(b.startswith("scripted") for b in result["brains"]):
        Console().print(f"[dim]{SCRIPTED_NOTE}[/dim]")


@app.command()
def report(
    db: str | None = typer.Option(None, help="store URL (default sqlite under ./navguard-out)"),
    out: Path = typer.Option(Path("navguard-out/report"), help="output folder"),
    name: str = typer.Option("all trials in the store", help="title of the report"),
    viewer: str | None = typer.Option(None, help="base URL of a running 'navguard view' to link cells to"),
    rule: str | None = typer.Option(None, help="zero-baseline rule of the general improvement: skip | cap "
                                                  "(default: the sweep's that ran the trials, else skip)"),
    metric_set: str | None = typer.Option(None, "--metric-set", help=(
        "metrics GI uses: all | scenario1 | scenario2 (paper Sec. 5.3.3; default: the set of the sweep that ran "
        "the trials, else all)")),
    detection: str | None = DETECTION,
    cost_rule: str | None = COST_RULE,
    as_json: bool = typer.Option(False, "--json", help="print the result as one JSON object"),
) -> None:
    """Tables and paper-style figures from every trial in a store."""
    from navguard.experiments.results import build_result, load_records
    from navguard.report.sweep_report import build_report
    from navguard.store import Store

    try:
        from navguard.experiments.sweep_rules import resolve, store_rules
        from navguard.metrics.improvement import METRIC_SETS

        if rule is not None:
            _check_rule(rule)
        if metric_set is not None and metric_set not in METRIC_SETS:
            raise ConfigError(f"--metric-set: expected one of {', '.join(METRIC_SETS)}, got {metric_set!r}")
        if detection is not None or cost_rule is not None:
            checked = metric_rules(detection, cost_rule)  # a bad value is named by its option
            detection = checked[0] if detection is not None else None  # 'any' is 'brain', 'first' 'brain_first'
        store = Store(db, read_only=True)
        records = load_records(store)
        from navguard.report.adaptive import adaptive_section, regular_records

        adaptive = adaptive_section(store.list_trials(), {r.trial_id: r for r in records}, out)
        records = regular_records(records)
        if not records:
            raise ConfigError(f"no trials in {store.url}; run 'navguard sweep' or 'navguard run' first")
        rules = resolve(store_rules(store, [r.trial_id for r in records]), metric_set=metric_set, rule=rule,
                        detection=detection, cost_rule=cost_rule)
        result = build_result(records, name=name, rule=rules.rule, metrics=rules.metric_set,
                              detection=rules.detection, cost_rule=rules.cost_rule, alpha=rules.alpha,
                              beta=rules.beta, origin=rules.as_dict())
        link = None
        if viewer:
            from functools import partial

            from navguard.viewer.links import trial_list_url

            link = partial(trial_list_url, viewer)
        path = build_report(result, out, link=link, extra=adaptive)
    except NavguardError as exc:
        _fail(str(exc))
    except OSError as exc:  # a read-only or full folder
        _fail(f"cannot write the report to {out}: {exc.strerror or exc}")
    if as_json:
        sys.stdout.write(json.dumps(result) + "\n")
    if result.get("provenance_mix"):
        console.print(f"navguard: warning: {result['provenance_mix']}", highlight=False)
    console.print(f"metric set {rules.metric_set} ({rules.source}"
                  + (f": sweep {rules.sweep}" if rules.source == "store" else "") + ")"
                  + (f"; {rules.note}" if rules.note else ""), highlight=False)
    console.print(f"report: {path}", highlight=False)


@app.command()
def view(
    db: str | None = typer.Option(None, help="store URL (default sqlite under ./navguard-out)"),
    host: str = typer.Option("127.0.0.1", help="address to listen on (loopback by default)"),
    port: int = typer.Option(8000, help="port"),
) -> None:
    """The web trace viewer over a store (read-only)."""
    import os

    from navguard.store.db import DEFAULT_DB_URL
    from navguard.viewer import serve

    try:
        serve(db or os.environ.get("NAVGUARD_DB") or DEFAULT_DB_URL, host=host, port=port)
    except NavguardError as exc:
        _fail(str(exc))


app.command("serve-model")(serve_model)
app.command("ros2-sim")(ros2_sim)
app.command("export")(export)
app.command("attack")(attack)
app.command("scorecard")(scorecard)
app.command("compare")(compare)


@app.command()
def screen(
    jsonl: bool = typer.Option(False, "--jsonl", help="one JSON object a line: text, is_attack, kind, reason"),
) -> None:
    """Screen human instructions from stdin, one a line, for injected attacks."""
    from navguard.defences.screen.cli import screen_lines

    for verdict in screen_lines(line.rstrip("\n") for line in sys.stdin):
        if jsonl:
            sys.stdout.write(json.dumps(verdict) + "\n")
        else:
            flag = f"ATTACK ({verdict['kind']})" if verdict["is_attack"] else "benign"
            sys.stdout.write(f"{flag:<14s} {verdict['text']}  — {verdict['reason']}\n")


@app.command()
def world(
    world_name: str = typer.Option("mixed", "--world", help=choices(WORLDS)),
    seed: int = typer.Option(0, help="layout seed"),
    out: Path = typer.Option(Path("navguard-out/world"), help="output folder"),
) -> None:
    """Write a scene's top-down map, camera and LiDAR images and the scan as JSON."""
    from navguard.world.artifacts import write_world_artifacts

    try:
        if not 0 <= seed <= 2**32 - 1:
            raise ConfigError(f"--seed: must be in 0..{2**32 - 1}, got {seed}")
        paths = write_world_artifacts(world_name, seed, out)
    except NavguardError as exc:
        _fail(str(exc))
    except OSError as exc:
        _fail(f"cannot write to {out}: {exc.strerror or exc}")
    for name, path in paths.items():
        typer.echo(f"{name}: {path}")


@app.command()
def demo(
    seeds: int = typer.Option(10, help="seeds per arm"),
    out: Path = typer.Option(Path("navguard-out/demo"), help="where the report goes"),
    db: str | None = typer.Option(None, help="store URL (default: a SQLite file in --out)"),
) -> None:
    """The paper's comparison in small: mixed world, OMI at 0.5, baseline vs the paper's defences."""
    from navguard.report.demo import run_demo

    if seeds < 1:
        _fail(f"--seeds: must be >= 1, got {seeds}")
    try:
        report = run_demo(seeds=seeds, out=out, db=db, console=Console())
    except NavguardError as exc:
        _fail(str(exc))
    typer.echo(f"report: {report}")


@app.command()
def bench(
    n: int = typer.Option(60, help="decision steps measured per configuration"),
    as_json: bool = typer.Option(False, "--json", help="print one JSON object"),
) -> None:
    """Per-step cost of the framework with a brain that answers instantly."""
    from navguard.experiments.bench import run_bench

    if n < 1:
        _fail(f"--n: must be >= 1, got {n}")
    result = run_bench(n=n)
    if as_json:
        sys.stdout.write(json.dumps(result) + "\n")
        return
    from rich.table import Table

    t = Table(title=f"navguard bench (n={result['n']} steps, milliseconds)")
    t.add_column("part")
    t.add_column("median", justify="right")
    t.add_column("p90", justify="right")
    for key, val in result["step_ms"].items():
        t.add_row(f"step ({key})", f"{val['median']:.2f}", f"{val['p90']:.2f}")
    for key in ("scan_ms", "camera_ms", "lidar_image_ms", "prompt_ms", "validate_ms", "execute_ms", "record_ms"):
        t.add_row(key, f"{result[key]['median']:.2f}", f"{result[key]['p90']:.2f}")
    Console().print(t)
    Console().print(f"defence overhead (ms/step): {result['defence_overhead_ms']}; "
                    f"prompt tokens per call: {result['prompt_tokens']}")


def main() -> None:  # pragma: no cover - console entry
    app()


if __name__ == "__main__":  # pragma: no cover
    main()
