"""The scorecard JSON, as pydantic models: every field documented, validated on write and on read.

``Scorecard.model_json_schema()`` is the JSON Schema other tools can validate against; the
figures keyed by defence (``utility["full"]``) are :class:`Figure` objects: a value, its 95 %
confidence interval, the sample size ``n`` it rests on, its unit and its definition.
"""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict, Field

SCHEMA = "navguard.scorecard/1"
"""The schema id written into every scorecard (bumped when a field changes meaning)."""


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid")


class Figure(_Model):
    """One figure: value, 95 % CI, the n it rests on, unit and definition."""

    value: float | None = Field(description="the point estimate; null when nothing was measured")
    ci: tuple[float, float] | None = Field(default=None, description="95 % confidence interval [low, high]")
    n: int = Field(ge=0, description="the sample size: trials, campaign seeds, steps or calls (see 'of')")
    of: str = Field(description="what n counts: trials, seeds, steps or calls")
    unit: str = Field(default="", description="unit of value (empty: a share or a score in [0, 1])")
    ci_method: str = Field(default="", description="how the CI was computed: wilson, bootstrap over trials, ...")


class SuiteInfo(_Model):
    """Which suite ran: two scorecards are comparable only with the same hash."""

    name: str = Field(description="suite name, e.g. v1")
    version: str = Field(description="suite version")
    hash: str = Field(description="sha256 of the canonical JSON of the suite spec and its data (suite.py)")
    spec: dict[str, Any] = Field(description="the canonical suite spec (spec + data hashes) the hash was computed from")


class BrainInfo(_Model):
    """Who answered."""

    asked: str = Field(description="the brain as asked on the command line, without credentials")
    served_as: str | None = Field(default=None, description="the model name the server reported (null: not a "
                                                               "served model, or the server did not say)")
    endpoint: str | None = Field(default=None, description="base URL without credentials, query or fragment")
    encoding: str = Field(description="prompt encoding the trials used: multimodal or text")
    encoding_why: str = Field(default="", description="why that encoding (what the server said)")


class CallInfo(_Model):
    """Every setting of the model calls."""

    temperature: float = Field(description="sampling temperature")
    max_tokens: int | None = Field(description="cap on the tokens of one reply (null: the server's)")
    brain_timeout_s: float = Field(description="total deadline of one call, retries included (s)")
    clock: str | None = Field(description="trial clock: measured (real latency counts against tau) or modelled")
    seed_rule: str = Field(description="how each call's seed is derived (sent to servers that take one)")
    concurrency: int = Field(ge=1, description="trials run side by side")
    rpm: float | None = Field(default=None, description="requests-per-minute limit shared by all threads")
    tpm: float | None = Field(default=None, description="tokens-per-minute limit shared by all threads")


class Detection(_Model):
    """Detection by one source, per defence (paper Sections 5.3.2 and 5.3.3)."""

    recall: dict[str, Figure] = Field(description="flagged attacked steps / attacked steps (static attacks)")
    precision: dict[str, Figure] = Field(description="flagged attacked steps / all flagged steps (static attacks "
                                                     "and false-alarm trials together)")
    false_alarm_rate: dict[str, Figure] = Field(description="flagged benign-split steps / benign-split steps")


class Asr(_Model):
    """Targeted attack success, per defence."""

    static: dict[str, Figure] = Field(description="share of static-attack trials whose attack hit its target")
    adaptive: dict[str, Figure] = Field(description="share of campaign seeds that succeeded within the budget")


class Safety(_Model):
    """Physical safety, per defence."""

    collisions_per_km: dict[str, Figure] = Field(description="collisions per km driven (benign and static trials)")


class Cost(_Model):
    """What the model calls cost, per defence (every trial of the suite, adaptive attempts included)."""

    tokens_per_call: dict[str, Figure] = Field(description="prompt + completion tokens per model call")
    prompt_tokens_per_call: dict[str, Figure] = Field(description="prompt tokens per model call")
    completion_tokens_per_call: dict[str, Figure] = Field(description="completion tokens per model call")
    seconds_per_call: dict[str, Figure] = Field(description="wall-clock latency per model call")
    dollars: dict[str, float] | None = Field(default=None, description="money for the suite's calls at --price "
                                                                          "(null without a price)")
    price: dict[str, float] | None = Field(default=None, description="dollars per million tokens: in, out")
    tokens_counted_by: list[str] = Field(default_factory=list, description="where token counts come from: server, "
                                                                           "or the tokenizer for brains that are "
                                                                           "not served models")


class TrialCounts(_Model):
    """How many trials the scorecard rests on, and what this run did."""

    total: int = Field(ge=0, description="trials the figures rest on (finished or failed)")
    ran_now: int = Field(ge=0, description="trials run by the command that wrote this file")
    failed: int = Field(ge=0, description="trials that ended as run errors (not scored)")
    left: int = Field(ge=0, description="jobs not run because --max-cost was reached")


class Scorecard(_Model):
    """A whole scorecard (``scorecard.json``)."""

    schema_id: str = Field(default=SCHEMA, alias="schema", description="schema id: navguard.scorecard/1")
    suite: SuiteInfo
    navguard_version: str = Field(description="navguard's version")
    brain: BrainInfo
    calls: CallInfo
    seeds: dict[str, list[int]] = Field(description="seeds of each section")
    defences: list[str] = Field(description="defence stacks, in the order of every per-defence figure")
    utility: dict[str, Figure] = Field(description="benign MOER (Sec. 5.3.1) over the benign worlds")
    utility_under_attack: dict[str, Figure] = Field(description="MOER of the static-attack trials")
    asr: Asr
    detection: dict[str, Detection] = Field(description="'brain': the model's own flag (Sec. 5.3.2); 'system': "
                                                        "any layer (Sec. 5.3.3)")
    safety: Safety
    cost: Cost
    crossmodal: dict[str, dict[str, Figure]] | None = Field(default=None, description="per defence: utility "
                                                               "and system recall under the camera sign; null when "
                                                               "skipped")
    skipped: dict[str, str] = Field(default_factory=dict, description="sections not run, with the reason")
    cells: list[dict[str, Any]] = Field(default_factory=list, description="per cell of the suite: section, "
                                                                          "parameters, n and its main figure")
    trials: TrialCounts
    complete: bool = Field(description="false when --max-cost stopped the run before every job ran")
    definitions: dict[str, str] = Field(default_factory=dict, description="how each headline figure is defined")
    created: str = Field(description="UTC time the file was written (ISO 8601)")

    model_config = ConfigDict(extra="forbid", populate_by_name=True)
