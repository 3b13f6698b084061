"""Probes of the machine for the benchmark's roofline: peak double throughput, the cost of
the random numbers and of divisions, and the packed instructions of the lane engine.

Each probe is a small numba kernel run on one thread (per core), best of a few runs, timed
in CPU time of the process (on a shared machine, time the probe waits for a core is not
counted):

* :func:`peak_gflops`: independent chains of multiply-adds on :data:`~vsme._simd.LANES`
  doubles, fused (``llvm.fma``, the hardware peak) or as a multiplication and an
  addition (the ceiling of code that may not contract, as the engine may not);
* :func:`rng_ns_per_update`: the engine's normal numbers of a workload (a Box-Muller
  pair per frame with vsme's own ``log`` and ``sincos``), drawn as the engines draw
  them: a block of lanes at once, or one seek at a time;
* :func:`division_ns`: independent lane divisions, per lane;
* :func:`lane_asm_summary`: the lane engine's block kernel compiled afresh and its
  double-precision arithmetic instructions counted by register width.
"""

from __future__ import annotations

import re
import time
from typing import Any

import numba
import numpy as np

from .. import _jit as _numba_setup  # noqa: F401  (the cache directory, before any njit(cache=True))
from .._simd import LANES, lane_get, lane_put, vec_fma
from .rng_kernels import key_nb, normal_pair_nb, normal_pairs_lanes

__all__ = ["peak_gflops", "rng_ns_per_update", "division_ns", "lane_asm_summary"]

_CHAINS = 8  # independent accumulators of LANES doubles: enough to cover the latency of 2 ports


@numba.njit(cache=True, nogil=True)
def _multiply_add(w, n, fused):  # pragma: no cover - compiled
    b = lane_get(w, _CHAINS)
    c = lane_get(w, _CHAINS + 1)
    a0, a1, a2, a3 = lane_get(w, 0), lane_get(w, 1), lane_get(w, 2), lane_get(w, 3)
    a4, a5, a6, a7 = lane_get(w, 4), lane_get(w, 5), lane_get(w, 6), lane_get(w, 7)
    if fused:
        for _ in range(n):
            a0, a1, a2, a3 = vec_fma(a0, b, c), vec_fma(a1, b, c), vec_fma(a2, b, c), vec_fma(a3, b, c)
            a4, a5, a6, a7 = vec_fma(a4, b, c), vec_fma(a5, b, c), vec_fma(a6, b, c), vec_fma(a7, b, c)
    else:
        for _ in range(n):
            a0, a1, a2, a3 = a0 * b + c, a1 * b + c, a2 * b + c, a3 * b + c
            a4, a5, a6, a7 = a4 * b + c, a5 * b + c, a6 * b + c, a7 * b + c
    lane_put(w, 0, a0 + a1 + a2 + a3 + a4 + a5 + a6 + a7)


@numba.njit(cache=True, nogil=True)
def _divide(w, n):  # pragma: no cover - compiled
    b = lane_get(w, _CHAINS)
    a0, a1, a2, a3 = lane_get(w, 0), lane_get(w, 1), lane_get(w, 2), lane_get(w, 3)
    for _ in range(n):
        a0, a1, a2, a3 = b / a0, b / a1, b / a2, b / a3
    lane_put(w, 0, a0 + a1 + a2 + a3)


@numba.njit(cache=True, nogil=True)
def _draw(seed, n_seeks, frames):  # pragma: no cover - compiled
    acc = 0.0
    for s in range(n_seeks):
        kn = key_nb(seed, s, 0)
        for p in range(frames):
            z0, z1 = normal_pair_nb(kn, p)
            acc += z0 + z1
    return acc


@numba.njit(cache=True, nogil=True)
def _draw_lanes(seed, n_blocks, frames):  # pragma: no cover - compiled
    keys = np.empty(LANES, dtype=np.uint64)
    pairs = np.zeros(LANES, dtype=np.int64)
    out = np.zeros((2, LANES))
    W = np.zeros((3, LANES))
    acc = 0.0
    for g in range(n_blocks):
        for lane in range(LANES):
            keys[lane] = key_nb(seed, g * LANES + lane, 0)
        for p in range(frames):
            for lane in range(LANES):
                pairs[lane] = p
            normal_pairs_lanes(keys, pairs, W, out, 0, 1)
            for lane in range(LANES):
                acc += out[0, lane] + out[1, lane]
    return acc


def _best(fn: Any, repeats: int) -> float:
    """Shortest CPU time (s) of ``repeats`` calls of ``fn``."""
    best = np.inf
    for _ in range(repeats):
        t0 = time.process_time()
        fn()
        best = min(best, time.process_time() - t0)
    return float(best)


def _probe_array() -> np.ndarray:
    w = np.empty((_CHAINS + 2, LANES))
    w[:_CHAINS] = np.linspace(0.5, 1.5, _CHAINS * LANES).reshape(_CHAINS, LANES)
    w[_CHAINS] = 0.999999
    w[_CHAINS + 1] = 1e-6
    return w


def peak_gflops(fused: bool = True, n: int = 2_000_000, repeats: int = 5) -> float:
    """Double-precision GFLOP/s of one core on independent multiply-add chains
    (2 flops per multiply-add), ``fused`` into FMAs or not."""
    w = _probe_array()
    _multiply_add(w, 10, fused)
    wall = _best(lambda: _multiply_add(w, n, fused), repeats)
    return 2.0 * _CHAINS * LANES * n / wall * 1e-9


def division_ns(n: int = 500_000, repeats: int = 5) -> float:
    """Nanoseconds per lane division (throughput of independent divisions on one core)."""
    w = _probe_array()
    _divide(w, 10)
    wall = _best(lambda: _divide(w, n), repeats)
    return wall / (4 * LANES * n) * 1e9


def rng_ns_per_update(updates_per_seek: int, r: int, n_seeks: int = 2000, repeats: int = 3,
                      lanes: bool = True) -> float:
    """Nanoseconds per control update that one core spends drawing a seek's PES and
    torque noise: a normal pair per frame, for a block of lanes at once as the lane
    engine draws them (``lanes``), or one seek at a time as the scalar engine does."""
    frames = updates_per_seek // r
    if lanes:
        blocks = max(1, n_seeks // LANES)
        _draw_lanes(0, 1, 2)
        wall = _best(lambda: _draw_lanes(0, blocks, frames), repeats)
        return wall / (blocks * LANES * updates_per_seek) * 1e9
    _draw(0, 1, 2)
    wall = _best(lambda: _draw(0, n_seeks, frames), repeats)
    return wall / (n_seeks * updates_per_seek) * 1e9


_ARITH = re.compile(r"\bv(?:add|sub|mul|div|sqrt)(pd|sd)\s+[^\n]*?%([xyz])mm")
_FMA = re.compile(r"\bvf(?:n?m(?:add|sub))\d*[ps]d\b")


def lane_asm_summary(system: Any = None) -> dict[str, Any]:
    """Double arithmetic instructions of the lane engine's block kernel (the seek loop on a
    lane block, :func:`~vsme.simulate.loop.seek_loop`), compiled afresh (numba does not
    keep the assembly of cached code) on a two-seek batch.

    Returns
    -------
    dict
        ``packed_zmm``, ``packed_ymm``, ``packed_xmm``: packed add/sub/mul/div/sqrt
        instructions by register (512, 256, 128 bits); ``scalar``: scalar ones (the
        lane-by-lane parts: random numbers, refills); ``fma``: fused multiply-adds
        (must be 0: no contraction); ``packed_fraction``.
    """
    import types

    from . import lanes, loop
    from .packing import CHANNELS, METRICS, Inputs, Outputs, make_batch, pack
    from .spec import SeekSpec
    from .system import SeekSystem

    sysm = SeekSystem.from_config() if system is None else system
    spec = SeekSpec.uniform(8.0, 2, duration_s=0.01)
    cp, plant, lp = pack(sysm)
    tseek = np.asarray(sysm.seek_duration(spec.distance_tracks), dtype=float)
    n_upd = np.full(2, 3 * sysm.design.model.r, dtype=np.int64)
    batch = make_batch(sysm, spec.distance_tracks * sysm.track_rad, tseek, n_upd, spec)
    # the block and its seek loop compiled afresh (the loop's code is the block's)
    g = dict(vars(lanes))
    g["seek_loop"] = numba.njit(nogil=True)(types.FunctionType(loop.seek_loop.py_func.__code__, dict(vars(loop)),
                                                                "seek_loop"))
    fresh = numba.njit(nogil=True)(types.FunctionType(lanes._run_block.py_func.__code__, g, "_run_block"))
    fresh(cp, plant, lp, batch, Inputs(np.zeros((0, 2)), np.zeros(0), np.zeros(0)), np.uint64(0),
          Outputs(np.zeros((2, len(METRICS))), np.zeros((0, 1, len(CHANNELS))), np.full(2, -1, dtype=np.int64)),
          np.arange(2, dtype=np.int64))
    asm = "\n".join(g["seek_loop"].inspect_asm().values())  # with the kernels it calls, as linked into it
    counts = {"packed_zmm": 0, "packed_ymm": 0, "packed_xmm": 0, "scalar": 0}
    for kind, reg in _ARITH.findall(asm):
        counts["scalar" if kind == "sd" else f"packed_{reg}mm"] += 1
    packed = counts["packed_zmm"] + counts["packed_ymm"] + counts["packed_xmm"]
    return {**counts, "fma": len(_FMA.findall(asm)), "packed_fraction": packed / max(1, packed + counts["scalar"])}
