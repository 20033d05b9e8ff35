"""The reproducibility promise under other numerical paths (docs/reproducibility.md).

The golden trials were written on one CPU. Another CPU of this kind can take other code paths
through the same wheels: numpy dispatches exp/log/tanh and float32 trigonometry by SIMD level
(AVX-512, AVX2), and OpenBLAS picks its dot/gemv kernels by CPU model (a Zen CPU runs the Haswell
kernels, this Xeon the SkylakeX ones). Each variant reruns the locked trials in a fresh process
with one of those paths forced, and must reproduce them bit for bit. A canary of numpy results
known to depend on the path shows that the variant really ran another path on this machine;
where it did not (a CPU without AVX-512 has nothing to disable), the variant says so and still
checks the trials.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

SCRIPT = Path(__file__).parents[1] / "data" / "make_golden.py"


def _cpu_flags() -> set[str]:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("flags"):
                return set(line.split(":", 1)[1].split())
    except OSError:
        pass
    return set()


def _variants() -> list[tuple[str, dict[str, str]]]:
    flags = _cpu_flags()
    out = [("numpy without AVX-512", {"NPY_DISABLE_CPU_FEATURES": "X86_V4"}),
           ("numpy without AVX2 and AVX-512", {"NPY_DISABLE_CPU_FEATURES": "X86_V3 X86_V4"}),
           ("one BLAS and OpenMP thread", {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"})]
    # OPENBLAS_CORETYPE is left alone where the machine sets it (older OpenBLAS builds need it there);
    # elsewhere a kernel set that this CPU can run is forced: Nehalem (SSE only) always, Haswell with AVX2+FMA
    if "OPENBLAS_CORETYPE" not in os.environ:
        out.append(("OpenBLAS Nehalem kernels", {"OPENBLAS_CORETYPE": "Nehalem"}))
        if {"avx2", "fma"} <= flags:
            out.append(("OpenBLAS Haswell kernels (as on a Zen CPU)", {"OPENBLAS_CORETYPE": "Haswell"}))
    return out


def _run(extra: dict[str, str]) -> tuple[int, dict]:
    env = {**os.environ, **extra}
    p = subprocess.run([sys.executable, str(SCRIPT), "--check", "--json"], env=env, capture_output=True,
                       text=True, timeout=300)
    lines = [ln for ln in p.stdout.splitlines() if ln.startswith("{")]
    assert lines, f"no result from the check ({p.returncode}): {p.stderr[-2000:]}"
    return p.returncode, json.loads(lines[-1])


@pytest.fixture(scope="module")
def baseline() -> dict:
    rc, out = _run({})
    assert rc == 0 and not out["problems"], "\n".join(out["problems"])
    return out


@pytest.mark.parametrize("name,extra", _variants(), ids=[v[0] for v in _variants()])
def test_locked_trials_are_identical_on_another_numerical_path(baseline, name, extra):
    rc, out = _run(extra)
    assert rc == 0 and not out["problems"], f"{name}: " + "\n".join(out["problems"])
    moved = [i for i, (a, b) in enumerate(zip(baseline["digests"], out["digests"])) if a != b]
    assert not moved, (f"{name}: golden trial(s) {moved} match their rounded records but not bit for bit "
                       "(full-precision observations differ): a computation on the trial path depends on the CPU")
    if "THREADS" in " ".join(extra):
        return  # thread counts must change nothing at all, canary included
    if all(baseline["canary"][k] == out["canary"][k] for k in baseline["canary"]):
        pytest.skip(f"{name}: trials identical, but this CPU took the same numerical path (nothing to disable)")
