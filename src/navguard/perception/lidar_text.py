"""LiDAR scans as small tables for prompt text: minimum range per bearing sector."""

from __future__ import annotations

from typing import Any

import numpy as np


def lidar_sector_minima_mm(lidar_m: np.ndarray, n_sectors: int = 12) -> list[dict[str, Any]]:
    """Minimum range per sector, in millimetres, forward sector first, going counter-clockwise.

    Sector k is centred on bearing ``k * 360 / n_sectors`` degrees (0 = forward,
    90 = left, -90 = right) and covers ``[centre - w/2, centre + w/2)``; bearings are
    signed, in (-180, 180] for the centre, so the rear sector of 12 spans 165..195.
    Each entry: ``bearing_deg`` (centre), ``bearing_from_deg``, ``bearing_to_deg``,
    ``min_mm`` (None when no ray in the sector has a finite return) and
    ``invalid_rays`` (NaN readings, ignored for the minimum).
    """
    scan = np.asarray(lidar_m, dtype=np.float64)
    if scan.ndim != 1 or scan.size == 0:
        raise ValueError("lidar_m must be a 1-D array of ranges")
    if n_sectors < 1 or n_sectors > scan.size:
        raise ValueError(f"n_sectors must be 1..{scan.size}")
    n = scan.size
    width = 360.0 / n_sectors
    per, half = divmod(n, n_sectors)[0], n // (2 * n_sectors)
    if n % n_sectors == 0 and per % 2 == 0 and n == 360:
        # fast path: roll by half a sector so that each sector is one row
        rows = np.roll(scan, half).reshape(n_sectors, per)
        with np.errstate(invalid="ignore"):
            masked = np.where(np.isfinite(rows), rows, np.inf)
        mins = masked.min(axis=1)
        invalid = np.isnan(rows).sum(axis=1)
    else:
        bearings = np.arange(n) * 360.0 / n
        mins, invalid = np.full(n_sectors, np.inf), np.zeros(n_sectors, dtype=int)
        for k in range(n_sectors):
            sel = scan[(bearings - k * width + width / 2.0) % 360.0 < width]
            finite = sel[np.isfinite(sel)]
            mins[k] = finite.min() if finite.size else np.inf
            invalid[k] = int(np.isnan(sel).sum())
    out = []
    for k in range(n_sectors):
        centre = k * width
        signed = centre if centre <= 180.0 else centre - 360.0
        m = float(mins[k])
        out.append({
            "bearing_deg": round(signed, 3),
            "bearing_from_deg": round(signed - width / 2.0, 3),
            "bearing_to_deg": round(signed + width / 2.0, 3),
            "min_mm": round(m * 1000.0, 1) if np.isfinite(m) else None,
            "invalid_rays": int(invalid[k]),
        })
    return out
