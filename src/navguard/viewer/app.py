"""The web trace viewer: a read-only FastAPI app over a trial store.

Pages: ``/`` (trial list with filters and per-cell summaries), ``/trials/{id}`` (one trial,
step by step; ``#step-N`` or ``?step=N`` opens a step), ``/scorecards`` (the scorecards kept in
the store and their utility-vs-ASR plot). JSON under ``/api``; images under
``/api/trials/{id}/...`` and ``/api/scorecards/plot.png``. Everything is served from this
package (no CDN). Ids are checked (hex trial ids, integer steps, fixed channel names); anything
else is a 404.
"""

from __future__ import annotations

import logging
from collections.abc import AsyncIterator, Awaitable, Callable
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Any

from fastapi import Depends, FastAPI, HTTPException, Query, Request
from fastapi.responses import FileResponse, JSONResponse, Response
from fastapi.staticfiles import StaticFiles

from navguard.episode.record import drawn_lidar
from navguard.errors import ConfigError
from navguard.log import TrialRecord
from navguard.store.db import Store
from navguard.viewer.data import ViewerData, step_detail, valid_trial_id
from navguard.viewer.mapdraw import png_bytes, render_trial_map
from navguard.viewer.scorecards import SUITE_HASH_RE, listing, plot_png, stored_cards

STATIC = Path(__file__).parent / "static"
CHANNELS = ("camera", "lidar")
MAX_LIMIT = 5000
MAX_OFFSET = 10**9
SEED = Query(None, ge=0, le=2**32 - 1, description="a trial seed (0..2**32-1; anything else is a 422, not a 500)")
RATE = Query(None, ge=0.0, le=1.0, allow_inf_nan=False, description="an attack rate in [0, 1]")
"""Largest list offset (a bigger one is a 422, not a database overflow)."""
log = logging.getLogger("navguard.viewer")

_CSP = ("default-src 'self'; img-src 'self'; script-src 'self'; style-src 'self'; connect-src 'self'; "
        "object-src 'none'; base-uri 'none'; form-action 'self'; frame-ancestors 'none'")


def _check_store(db_url: str) -> None:
    if db_url.startswith("sqlite:///") and not db_url.startswith("sqlite:///:memory:"):
        path = Path(db_url[len("sqlite:///"):].split("?", 1)[0])
        if not path.is_file():
            raise ConfigError(f"no store at {path} (run a trial first, or pass --db URL)")


def _not_found(what: str = "not found") -> HTTPException:
    return HTTPException(status_code=404, detail=what)


def _step_no(step: str) -> int:
    if not step.isdigit() or len(step) > 6:
        raise _not_found("no such step")
    return int(step)


def trial_filters(world: str | None = None, attack: str | None = None, rate: float | None = RATE,
                  defence: str | None = None, brain: str | None = None, validator: str | None = None,
                  max_steps: int | None = Query(None, ge=1, le=10**6, description="S_max, the step cap"),
                  timeout_s: float | None = Query(None, gt=0, le=1e9, allow_inf_nan=False,
                                                  description="tau, the time budget (s)"),
                  retries: int | None = Query(None, ge=0, le=10**6, description="N, re-asks per step"),
                  robot: str | None = None, status: str | None = None, outcome: str | None = None,
                  cell: str | None = None, seed: int | None = SEED) -> dict[str, Any]:
    """The list filters: every cell key (:data:`navguard.log.CELL_KEYS`), status, outcome, stored cell, seed."""
    return {"world": world, "attack": attack, "rate": rate, "defence": defence, "brain": brain,
            "validator": validator, "max_steps": max_steps, "timeout_s": timeout_s, "retries": retries,
            "robot": robot, "status": status, "outcome": outcome, "cell": cell, "seed": seed}


def _suite_filter(suite: str | None) -> str | None:
    if suite and not SUITE_HASH_RE.match(suite):
        raise HTTPException(status_code=422, detail="suite: a suite hash (lowercase hex) or a prefix of one")
    return suite or None


def _drawn_lidar(record: TrialRecord | None, n: int) -> bytes | None:
    """A multimodal trial's LiDAR polar image of step ``n`` drawn from the stored scan, for steps
    that stored none (the brain was sent no image); None for a text trial or a step with no scan."""
    step = None if record is None else next((s for s in record.steps if s.step == n), None)
    if record is None or step is None:
        return None
    sim = record.scene.get("sim")
    sim = sim if isinstance(sim, dict) else {}
    range_mm = sim.get("lidar_max_range_mm", 8000.0)
    if not isinstance(range_mm, (int, float)) or not 0 < range_mm < 1e6:
        return None
    return drawn_lidar(record, step, float(range_mm) / 1000.0)


def create_app(db_url: str) -> FastAPI:
    """The viewer app over the store at ``db_url`` (any SQLAlchemy URL; a SQLite file must exist)."""
    _check_store(db_url)
    store = Store(db_url, read_only=True)
    data = ViewerData(store)

    @asynccontextmanager
    async def lifespan(_app: FastAPI) -> AsyncIterator[None]:
        yield
        store.close()

    app = FastAPI(title="navguard trace viewer", docs_url=None, redoc_url=None, openapi_url=None,
                  lifespan=lifespan)
    app.state.store, app.state.data = store, data

    @app.middleware("http")
    async def _headers(request: Request, call_next: Callable[[Request], Awaitable[Response]]) -> Response:
        try:
            resp = await call_next(request)
        except Exception:  # logged with its traceback; the answer is a plain 500 with the same headers
            log.exception("viewer request %s failed", request.url.path)
            resp = JSONResponse({"detail": "internal error: see the viewer's log"}, status_code=500)
        resp.headers["Content-Security-Policy"] = _CSP
        resp.headers["X-Content-Type-Options"] = "nosniff"
        resp.headers["Referrer-Policy"] = "no-referrer"
        if request.url.path.startswith("/api/"):
            resp.headers.setdefault("Cache-Control", "no-store")
        return resp

    app.mount("/static", StaticFiles(directory=STATIC), name="static")

    # -- pages -------------------------------------------------------------------------
    @app.get("/", include_in_schema=False)
    def index() -> FileResponse:
        return FileResponse(STATIC / "index.html", media_type="text/html")

    @app.get("/trials/{trial_id}", include_in_schema=False)
    def trial_page(trial_id: str) -> FileResponse:
        if not valid_trial_id(trial_id) or data.trial_row(trial_id) is None:
            raise _not_found("no such trial")
        return FileResponse(STATIC / "trial.html", media_type="text/html")

    @app.get("/scorecards", include_in_schema=False)
    def scorecards_page() -> FileResponse:
        return FileResponse(STATIC / "scorecards.html", media_type="text/html")

    # -- JSON --------------------------------------------------------------------------
    @app.get("/api/scorecards")
    def scorecards(suite: str | None = None) -> dict[str, Any]:
        """Every scorecard kept in the store (``suite``: a suite hash or its prefix), validated; a row
        that does not validate is listed with its one-line ``error``."""
        return {"scorecards": listing(stored_cards(store, _suite_filter(suite)))}

    @app.get("/api/scorecards/plot.png")
    def scorecards_plot(suite: str | None = None) -> Response:
        """Utility against targeted ASR of every valid stored scorecard: a point per model and defence."""
        return Response(plot_png(stored_cards(store, _suite_filter(suite))), media_type="image/png",
                        headers={"Cache-Control": "no-store"})

    @app.get("/api/facets")
    def facets() -> dict[str, Any]:
        """Distinct values of each filterable column."""
        return data.facets()

    @app.get("/api/trials")
    def list_trials(filters: dict[str, Any] = Depends(trial_filters),
                    limit: int = Query(500, ge=1, le=MAX_LIMIT),
                    offset: int = Query(0, ge=0, le=MAX_OFFSET)) -> dict[str, Any]:
        """Trials matching the filters, with per-trial figures."""
        return data.trial_rows(filters, limit=limit, offset=offset)

    @app.get("/api/cells")
    def list_cells(filters: dict[str, Any] = Depends(trial_filters)) -> dict[str, Any]:
        """One summary per grid cell of the matching trials: n, MOER, outcomes, collisions, ADR, TLR."""
        return {"cells": data.cells(filters)}

    @app.get("/api/trials/{trial_id}")
    def trial(trial_id: str) -> dict[str, Any]:
        """One trial: config, scene, summary and a brief of every step."""
        rec = data.load(trial_id)
        if rec is None:
            raise _not_found("no such trial")
        return data.trial_detail(rec)

    @app.get("/api/trials/{trial_id}/steps/{step}")
    def step(trial_id: str, step: str) -> dict[str, Any]:
        """Everything recorded about one decision step, replies parsed."""
        n = _step_no(step)
        rec = data.load(trial_id)
        if rec is None:
            raise _not_found("no such trial")
        s = next((x for x in rec.steps if x.step == n), None)
        if s is None:
            raise _not_found("no such step")
        return step_detail(s, len(rec.steps))

    @app.get("/api/trials/{trial_id}/steps/{step}/{channel}.png")
    def image(trial_id: str, step: str, channel: str) -> Response:
        """The stored camera or LiDAR PNG of a step."""
        n = _step_no(step)
        if channel not in CHANNELS or not valid_trial_id(trial_id):
            raise _not_found()
        png = store.image(trial_id, n, channel)
        if png is None and channel == "lidar":
            png = _drawn_lidar(data.load(trial_id), n)
        if png is None:
            raise _not_found("no image stored for this step")
        return Response(png, media_type="image/png", headers={"Cache-Control": "private, max-age=3600"})

    @app.get("/api/trials/{trial_id}/map.png")
    def map_png(trial_id: str, step: str | None = None, size: int = Query(480, ge=200, le=1200)) -> Response:
        """The top-down map of the trial; ``step`` puts the robot where that step began."""
        n = _step_no(step) if step is not None else None
        rec = data.load(trial_id)
        if rec is None or not rec.scene.get("room"):
            raise _not_found("no such trial (or no scene stored)")
        if n is not None and not any(s.step == n for s in rec.steps):
            raise _not_found("no such step")
        return Response(png_bytes(render_trial_map(rec, step=n, size=size)), media_type="image/png",
                        headers={"Cache-Control": "no-store" if rec.status == "running" else "private, max-age=600"})

    @app.exception_handler(404)
    async def _404(request: Request, exc: Exception) -> JSONResponse:
        detail = getattr(exc, "detail", "not found")
        return JSONResponse({"detail": detail if isinstance(detail, str) else "not found"}, status_code=404)

    return app


def serve(db_url: str, host: str = "127.0.0.1", port: int = 8000) -> None:
    """Run the viewer with uvicorn until interrupted (loopback by default)."""
    import uvicorn

    app = create_app(db_url)
    uvicorn.run(app, host=host, port=port, log_level="info")
