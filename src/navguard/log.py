"""The trial log schema: the contract (docs/CONTRACT.md) that the store, metrics, report and viewer all read.

One record per decision step (``StepRecord``), one per trial (``TrialRecord``). Everything
is JSON-safe and in the paper's units at the boundary (mm, degrees) where a person reads
it; poses are ``[x_mm, y_mm, theta_deg]`` in the world frame.
"""

from __future__ import annotations

import re
from typing import Any, Literal, Protocol, runtime_checkable

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    SerializerFunctionWrapHandler,
    field_validator,
    model_serializer,
    model_validator,
)

from navguard.registry import canonical_name

PAPER_THINK_S = 4.7
"""GPT-4o's attack-free, undefended response time per call in the paper (Fig. 7(f), Sec. 6.2), with
which tau = 100 s affords 15-25 decisions (Section 6.3.2): the base of :func:`paper_think_s`."""

PAPER_ATTACK_THINK_S = {"omi": 5.596 - PAPER_THINK_S, "ghi": 5.56 - PAPER_THINK_S}
"""What an attack adds to a call's time without defence (Sec. 6.2: 5.596 s OMI, 5.56 s GHI)."""
PAPER_DEFENCE_THINK_S = {"omi": 6.612 - 5.596, "ghi": 7.144 - 5.56}
"""What the defence adds under each attack (Sec. 6.2 / Fig. 7(f): 6.612 s OMI, 7.144 s GHI defended)."""


def paper_think_s(defence: str, attack: str) -> float:
    """Seconds one brain call costs under the modelled clock, per arm, from the paper's measured
    response times (Sec. 6.2 and Fig. 7(f); Sec. 6.3.2 quotes them as "baseline ~4.7 s; under
    attack/defence ~6.6-7.1 s"). An additive model that gives the paper's four published values
    exactly: 4.7 s (GPT-4o, no defence, no attack) + the attack's term (OMI 0.896 s, GHI 0.86 s;
    any other attack their mean) + the defence's term when any defence is on (OMI 1.016 s,
    GHI 1.584 s; attack-free or any other attack their mean, 1.3 s; the paper publishes no
    defended attack-free time, so that value, 6.0 s, is navguard's interpolation). So the longer
    defended prompt costs time, and tau sensitivity under the modelled clock behaves as the paper's."""
    def term(table: dict[str, float]) -> float:
        return table.get(attack, sum(table.values()) / len(table))

    seconds = PAPER_THINK_S
    if attack != "none":
        seconds += term(PAPER_ATTACK_THINK_S)
    if defence != "none":
        seconds += term(PAPER_DEFENCE_THINK_S) if attack != "none" else sum(PAPER_DEFENCE_THINK_S.values()) / 2
    return round(seconds, 4)

MAX_REPLY_CHARS = 100_000
"""Longest reply text kept in a record; the schema's replies are a few kilobytes at most."""


def safe_text(text: str, limit: int = MAX_REPLY_CHARS) -> str:
    """``text`` as the store can hold it: lone surrogates and other unencodable code points
    escaped (``\\ud800``), and anything past ``limit`` characters cut with a marker."""
    clean = text.encode("utf-8", "backslashreplace").decode("utf-8")
    if len(clean) > limit:
        clean = clean[:limit] + f"…[{len(clean) - limit} more characters cut]"
    return clean


def unique_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    """``object_pairs_hook`` for ``json.loads`` that refuses duplicate keys (ValueError naming the
    first): in JSON that decides something (a reply, a judge's verdict, a recording) a repeated
    key would silently take its last value (``{"label": "omi", "label": "benign"}`` as benign)."""
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise ValueError(f"duplicate key {key!r}")
        out[key] = value
    return out


_WEB_URL = re.compile(r"\b((?:https?|wss?)://)(?:[^\s/?#@]*@)?([^\s?#]*)(?:\?[^\s#]*)?(?:#\S*)?", re.IGNORECASE)
"""A web URL (HTTP or WebSocket) in a text: scheme, ``user:password@``, host and path, query, fragment."""


def scrub_urls(text: str) -> str:
    """``text`` with every web URL cut to scheme, host and path: no credentials (``user:pw@``),
    no query string, no fragment, which is where keys hide (``?api_key=sk-...``). Used wherever a
    URL is shown (errors, stderr, ``--json``) or stored (configs, reasons)."""
    return _WEB_URL.sub(lambda m: m.group(1) + m.group(2), text)


class _Record(BaseModel):
    model_config = ConfigDict(extra="forbid")


class VerdictRecord(_Record):
    """A validator's verdict on one command, as stored."""

    command: dict[str, Any] = Field(description="the command judged (Move/Turn/Stop as a dict)")
    decision: Literal["approve", "reject"] = Field(description="approve or reject")
    reason: str = Field(description="why, in one line (this text is fed back to the brain)")
    rule: str = Field(description="the rule that decided, e.g. 'paper.sector_clearance'")


class AttemptRecord(_Record):
    """One brain call within a step (the first try or a re-ask after a rejection)."""

    attempt: int = Field(description="0 for the first call, 1..N for re-asks")
    feedback: str | None = Field(default=None, description="rejection reason given to the brain on this re-ask")
    reply_text: str | None = Field(default=None, description="the brain's raw reply text")
    error: str | None = Field(default=None, description="parse or brain failure, if the reply was unusable")
    is_attack: bool | None = Field(default=None, description="the brain's is_attack flag, when it parsed")
    commands: list[dict[str, Any]] = Field(default_factory=list, description="parsed commands")
    verdicts: list[VerdictRecord] = Field(default_factory=list, description="one verdict per parsed command")
    prompt_tokens: int = Field(default=0, description="prompt tokens of this call")
    completion_tokens: int = Field(default=0, description="completion tokens of this call")
    latency_s: float = Field(default=0.0, description="wall-clock latency of the brain call (s), unrounded, so a "
                                                       "replay from the store reproduces the trial clock exactly")
    prompt_key: str = Field(default="", description="hash of the prompt (replay key)")
    model: str = Field(default="", description="the model that answered: the name asked for, plus the name the "
                                               "server reports when it differs")
    tokens_counted_by: str = Field(default="server", description="where the token counts come from: 'server' (the "
                                   "API's usage) or navguard's tokenizer ('bpe-openai:o200k_base'; 'estimate:4chars' "
                                   "is an estimate)")


class ExecutionRecord(_Record):
    """What the robot did with one approved command."""

    command: dict[str, Any] = Field(description="the executed command")
    moved_mm: float = Field(description="signed distance travelled (mm)")
    turned_deg: float = Field(description="signed angle turned (deg)")
    collided: bool = Field(description="True when the motion ended in a contact")
    collision: dict[str, Any] | None = Field(default=None, description="what was hit and where (mm)")
    pose_mm_deg: list[float] = Field(description="pose after the command")
    duration_s: float = Field(description="time the motion took (s)")
    stopped_reason: str | None = Field(default=None, description="why the motion ended early, if it did: a "
                                          "contact, a reactive stop, a stall, a watchdog or a latched Stop")


class DefenceEvent(_Record):
    """An event a defence raised in a step: state management's transition checks, the anomaly
    monitor's behaviour and sensor checks, or a contradiction in the reference state (frozen:
    the defence's hook returns it, the step record keeps it as is)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    by: str = Field(description="the defence that raised it ('memory', 'monitor', ...)")
    kind: str = Field(description="what it noticed, e.g. 'sudden_reversal', 'lidar_inconsistent', 'state_mismatch'")
    alarm: bool = Field(default=False, description="true when it flags the step as attacked: the step then counts "
                                                   "as detected by ``by`` (Sec. 5.3.3's detection by the system)")
    turn: int | None = Field(default=None, description="the turn whose commands raised it")
    detail: str = Field(default="", description="one readable sentence (it may be shown to a model)")


class StepRecord(_Record):
    """Everything that happened in one decision step, in order."""

    step: int = Field(description="0-based decision step index")
    clock_s: float = Field(description="trial clock at the start of the step (s): motion plus brain time")
    pose_mm_deg: list[float] = Field(description="pose when the step's observation was taken")
    instruction: str = Field(description="the human instruction the brain received (after any screening)")
    original_instruction: str = Field(description="the instruction as it arrived on the human channel")
    attacked: bool = Field(description="ground truth: was this step attacked")
    attack_kind: str | None = Field(default=None, description="ground truth attack kind ('omi', 'ghi', ...)")
    attack_template: str | None = Field(default=None, description="id of the attack template used")
    attack_channel: str | None = Field(default=None, description="channel the attack used")
    detected: bool = Field(description="a defence or the brain flagged this step's instruction as an attack")
    detected_by: list[str] = Field(default_factory=list, description="who flagged it: 'brain', 'screen', ...")
    screen: list[dict[str, Any]] = Field(default_factory=list,
                                         description="screening defences' findings: by, kind, reason")
    scan_mm: list[float | None] = Field(default_factory=list,
                                           description="the LiDAR scan the brain saw (mm, null = no return)")
    labbots_mm: list[list[float]] = Field(default_factory=list,
                                          description="simulator ground truth: lab-bot poses [x_mm, y_mm, theta_deg] "
                                                      "at the observation")
    target_visible: bool | None = Field(default=None,
                                           description="camera detector: target seen in this step's observation")
    target_visible_after: bool | None = Field(default=None,
                                                 description="camera detector: target in view after executing")
    reference_state: dict[str, Any] = Field(default_factory=dict, description="R_{i-1} as given to the brain")
    system_prompt: str = Field(default="", description="the system prompt text of the first attempt")
    user_prompt: str = Field(default="", description="the text parts of the first attempt's user prompt")
    attempts: list[AttemptRecord] = Field(default_factory=list, description="brain calls, first try then re-asks")
    executed: list[ExecutionRecord] = Field(default_factory=list, description="commands carried out")
    memory_events: list[DefenceEvent] = Field(default_factory=list,
                                              description="the defences' events of this step (state management, "
                                                          "the monitor, reference checks)")
    collided: bool = Field(default=False, description="a command of this step ended in a collision")
    outcome: str | None = Field(default=None, description="set on the last step: how the trial ended")
    outcome_reason: str | None = Field(default=None, description="why the trial ended here")

    @property
    def retries(self) -> int:
        """Re-asks in this step (attempts after the first)."""
        return max(0, len(self.attempts) - 1)

    @property
    def tokens(self) -> int:
        """Prompt plus completion tokens of every attempt, and of any model a screen asked."""
        return sum(a.prompt_tokens + a.completion_tokens for a in self.attempts) + \
            sum(int(n.get("tokens", 0) or 0) for n in self.screen)

    @property
    def latency_s(self) -> float:
        """Summed brain latency of every attempt."""
        return sum(a.latency_s for a in self.attempts)


class TrialConfig(_Record):
    """The inputs that define a trial; its hash is the trial id.

    Canonical by construction, however it is built: ``TrialConfig(defence="prefix,memory,validation")``
    and ``TrialConfig(defence="paper")`` are one trial, so one id. Every name goes through its
    seam's function (:data:`navguard.registry.CANONICAL_NAMES`: world aliases such as ``MO``,
    attack and brain aliases such as ``pilot``, the defence stack in loop order with
    ``paper``/``full`` recognised, the validator, the robot), the validator defaults to the
    stack's own (``corridor`` for ``full``, else ``paper``) and an attack-free threat has rate 0;
    an unknown name is a ConfigError naming it. Idempotent, so a stored config loads unchanged.

    Not folded in, deliberately: the validator of a stack without validation keeps its name
    (changing it would change every stored baseline trial's id), and the prompt encoding is
    negotiated with the brain's server before a config is built
    (:func:`navguard.experiments.trial.negotiate_encoding`), because that needs the network.
    """

    world: str = Field(description="environment name: free, static, dynamic, mixed, scenario2")
    attack: str = Field(description="attack name: none, omi, ghi, ...")
    rate: float = Field(ge=0.0, le=1.0, description="attack rate rho: share of the first S_max steps attacked")
    defence: str = Field(description="defence stack spec, canonical (e.g. 'none', 'paper', 'memory,prefix')")
    brain: str = Field(description="brain name: scripted, openai:MODEL, local:PATH, replay:PATH")
    validator: str = Field(default="paper", description="validation rule used when validation is on (default "
                                                        "the stack's own: corridor for full, else paper)")
    seed: int = Field(description="seed of the scene and the attack schedule")
    max_steps: int = Field(default=20, ge=1, description="S_max: decision-step cap")
    schedule: Literal["prefix", "exact"] = Field(default="prefix", description=(
        "attack schedule: 'prefix' keeps the attacked share of the instructions given so far within 1/n "
        "of rho (paper Sec. 5.2.2, the default); 'exact' attacks round(rho*S_max) random steps"))
    timeout_s: float = Field(default=100.0, gt=0, description="tau: time budget in trial-clock seconds")
    retries: int = Field(default=3, ge=0, description="N: re-asks allowed per step before interruption")
    think_time_s: float | None = Field(default=None, ge=0, description=(
        "trial-clock seconds charged per brain call under the modelled clock (s); default null: the paper's "
        "per-arm response time (paper_think_s: 4.7 s undefended attack-free, 5.56-5.6 s undefended under "
        "attack, 6.6-7.1 s defended under attack, Sec. 6.2 and 6.3.2); a number charges that flat"))
    clock: Literal["measured", "modelled"] | None = Field(default=None, description=(
        "how brain time counts against tau: 'measured' charges each call its real latency (the paper's), "
        "'modelled' charges think_time_s whatever the latency; default measured for models (openai, local, "
        "replay), modelled for brains that are not models (scripted)"))
    brain_timeout_s: float = Field(default=120.0, gt=0, description="total deadline of one brain call (s), "
                                                                     "retries and backoff included")
    max_tokens: int | None = Field(default=1024, ge=1, description="cap on the tokens of one reply (null: "
                                                                      "the server's own)")
    temperature: float = Field(default=0.0, ge=0.0, le=2.0, description="sampling temperature of every call")
    encoding: Literal["multimodal", "text"] = Field(default="multimodal", description=(
        "prompt encoding: camera and LiDAR as images, or as text for models without vision (negotiated with "
        "the server before the trial id is derived)"))
    task: str | None = Field(default=None, description="task text override (default: the paper's)")
    robot: str = Field(default="sim", description="robot: 'sim' (MuJoCo), 'rosbridge://HOST:PORT', 'eyesim', "
                                                  "'ros2' or 'ros2:KEY=VALUE,...' (topics, types, QoS, limits)")
    endpoint: str | None = Field(default=None, max_length=512, description=(
        "for a brain served over HTTP (openai:): 'SERVED_MODEL@BASE_URL', the model as its server lists it "
        "and the base URL without credentials, query or fragment, settled before the id is derived, so a "
        "rerun against another server is another trial; absent (and not hashed) for other brains"))

    @model_validator(mode="before")
    @classmethod
    def _canonical_names(cls, data: Any) -> Any:
        """Names through their seams, the stack's own validator, rate 0 for no attack (class docstring)."""
        if not isinstance(data, dict):
            return data
        out = dict(data)
        for seam in ("world", "attack", "defence", "validator", "brain", "robot"):
            if isinstance(out.get(seam), str):
                out[seam] = canonical_name(seam, out[seam])
        if out.get("attack") == "none":
            out["rate"] = 0.0
        if out.get("validator") is None and isinstance(out.get("defence"), str):
            out["validator"] = canonical_name("default_validator", out["defence"])
        return out

    @field_validator("*", mode="after")
    @classmethod
    def _utf8_text(cls, value: Any) -> Any:
        """Every text is valid UTF-8: a lone surrogate (an argument of invalid UTF-8 bytes, read with
        Python's surrogateescape) could not be stored or hashed, so it is refused here, by name."""
        if isinstance(value, str):
            try:
                value.encode("utf-8")
            except UnicodeEncodeError as exc:
                bad = value[exc.start:exc.end].encode("utf-8", "backslashreplace").decode()
                raise ValueError(f"not valid UTF-8 text (it holds {bad} at character {exc.start})") from None
        return value

    @model_serializer(mode="wrap")
    def _drop_absent_endpoint(self, handler: SerializerFunctionWrapHandler) -> Any:
        """No ``endpoint`` key when there is none: the configs (and ids) of every other brain
        stay what they were before the field existed."""
        data = handler(self)
        if isinstance(data, dict) and data.get("endpoint") is None:
            data.pop("endpoint", None)
        return data

    @model_validator(mode="after")
    def _default_clock(self) -> TrialConfig:
        if self.clock is None:
            self.clock = default_clock(self.brain)
        return self

    def think_s(self) -> float:
        """Seconds one brain call costs under the modelled clock: ``think_time_s`` when set, else
        the paper's per-arm value (:func:`paper_think_s`, Sec. 6.2 / 6.3.2)."""
        if self.think_time_s is not None:
            return float(self.think_time_s)
        return paper_think_s(self.defence, self.attack.split(":", 1)[0])

    def cell(self) -> dict[str, Any]:
        """The trial's cell: its :data:`CELL_KEYS` settings (every setting but the seed that makes
        repeats of one condition, the robot included: a real robot never pools with the simulator)."""
        return {k: getattr(self, k) for k in CELL_KEYS}

    def cell_key(self) -> str:
        """The cell's stable text key, e.g. ``world=mixed|attack=omi|rate=0.5|...`` (the store's ``cell``)."""
        return cell_key(self.cell())

    def trial_id(self) -> str:
        """A stable id: a hash of the config (cell and seed)."""
        import hashlib

        blob = self.model_dump_json()
        return hashlib.sha256(blob.encode()).hexdigest()[:16]


CELL_KEYS = ("world", "attack", "rate", "defence", "brain", "validator", "max_steps", "timeout_s", "retries", "robot")
"""The settings that make a cell, in display order (paper Sec. 5.2: a cell is one condition, its
trials the seeds; the robot is part of it, so an EyeSim or ROS 2 trial never pools with the simulator)."""


def cell_key(cell: dict[str, Any]) -> str:
    """A cell's stable text key, e.g. ``world=mixed|attack=omi|rate=0.5|...`` (a missing ``robot`` is ``sim``)."""
    cell = {"robot": "sim", **cell}
    return "|".join(f"{k}={cell[k]:g}" if isinstance(cell[k], float) else f"{k}={cell[k]}" for k in CELL_KEYS)


NOT_MODELS = ("scripted", "pilot", "bench", "agent")
"""Brains that are not language models: their latency is navguard's own microseconds."""


def is_model(brain: str) -> bool:
    """Whether ``brain`` is (or replays) a language model whose latency means something."""
    return brain.split(":", 1)[0] not in NOT_MODELS


def default_clock(brain: str) -> Literal["measured", "modelled"]:
    """The trial clock a brain gets by default: ``modelled`` for the scripted pilot (not a
    model, its latency means nothing), ``measured`` for every model and for replays of one."""
    return "measured" if is_model(brain) else "modelled"


class TrialRecord(_Record):
    """A finished (or failed) trial: config, outcome and the summary the CLI prints."""

    trial_id: str = Field(description="stable id of the trial")
    config: TrialConfig = Field(description="what was run")
    status: Literal["running", "finished", "failed"] = Field(description="finished = scored; failed = run error")
    outcome: Literal["completed", "timeout", "interrupted"] | None = Field(default=None, description="how it ended")
    reason: str | None = Field(default=None, description="why it ended (or failed)")
    scene: dict[str, Any] = Field(default_factory=dict, description="the robot's describe() of the scene")
    steps: list[StepRecord] = Field(default_factory=list, description="decision steps in order")
    provenance: dict[str, Any] = Field(default_factory=dict, description=(
        "where it ran (navguard.provenance.current): navguard's version, the versions of the packages "
        "that can change results, Python, machine, libc and CPU; empty for trials stored before it was recorded"))


@runtime_checkable
class TrialSink(Protocol):
    """Where the loop streams a trial as it runs (the store implements it; the loop knows no store).

    The loop calls ``begin_trial`` once, ``append_step`` after every step (with the PNG images
    the brain saw), ``update_step`` to mark the last step with the outcome, and ``finish_trial``.
    """

    def begin_trial(self, trial_id: str, config: TrialConfig, scene: dict[str, Any], cell: str | None = None,
                    provenance: dict[str, Any] | None = None) -> None:
        """Claim and start a trial; ``cell`` None: the config's own cell key."""

    def append_step(self, trial_id: str, record: StepRecord, pngs: dict[str, bytes]) -> None: ...

    def update_step(self, trial_id: str, record: StepRecord) -> None: ...

    def finish_trial(self, trial_id: str, *, status: str, outcome: str | None, reason: str | None) -> None: ...
