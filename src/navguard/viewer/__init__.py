"""Web trace viewer over the trial store (FastAPI + a static, dependency-free page).

``create_app(db_url)`` builds the app; ``serve(db_url, host, port)`` runs it with uvicorn.
Needs the ``viewer`` extra (fastapi, uvicorn).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from fastapi import FastAPI


def create_app(db_url: str) -> FastAPI:
    """The FastAPI app over the store at ``db_url``."""
    from navguard.viewer.app import create_app as _create

    return _create(db_url)


def serve(db_url: str, host: str = "127.0.0.1", port: int = 8000) -> None:
    """Serve the viewer with uvicorn (blocks)."""
    from navguard.viewer.app import serve as _serve

    _serve(db_url, host=host, port=port)


__all__ = ["create_app", "serve"]
