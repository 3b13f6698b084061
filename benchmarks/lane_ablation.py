"""Where the lane engine's time goes: the seek loop with one part removed at a time.

Each variant is the source of :func:`vsme.simulate.loop.seek_loop` with one call left
out (the settle bookkeeping, the noise draw, the plant period, the controller step, the
reference) or the modelled delay's reference currents switched off, compiled afresh
into the lane engine's block (:func:`vsme.simulate.lanes._run_block`, 2-D state) and, with
``--one-lane``, into the scalar engine's (:func:`vsme.simulate.kernel._one_lane`, 1-D
state); all run the same batch of the benchmark's seek (8 tracks, 10 ms) on one thread,
the variants alternating, best of ``--rounds``. The difference to the full loop is that
part's cost in CPU ns per step (the variants' results are not meaningful: they only
time)::

    python benchmarks/lane_ablation.py [--rounds 10] [--seeks 1024] [--one-lane]
"""

from __future__ import annotations

import argparse
import inspect
import textwrap
import time
import types

import numba
import numpy as np

from vsme.simulate import kernel, lanes
from vsme.simulate import loop as seek_loop_module
from vsme.simulate.packing import CHANNELS, Inputs, Outputs, make_batch, pack
from vsme.simulate.spec import SeekSpec
from vsme.simulate.system import SeekSystem

#: (what is removed, [(source line, replacement)])
VARIANTS: dict[str, list[tuple[str, str]]] = {
    "full": [],
    "bookkeeping": [("        _bookkeeping(F, t, ae, act, loop, track_rad)\n", "")],
    "delay reference currents": [("    lag = cp[P_LAG] > 0.0 and n_c > 2", "    lag = False")],
    "noise": [("            _frame_noise(keys, frame, W, F)\n", "")],
    "plant": [("            fr = _modal_period(X, SL, u_early, u_late, lane_get(F, F_GAIN), dist_a, coef, nsteps,"
               " slip_k, slip_cap,\n                               lane_get(F, F_FSCALE), viscous)\n",
               "            fr = u_late\n")],
    "controller step": [("        u, sat = _controller_update(cp, CS, i, y_meas, rp, rv, rpn, rvn, _update_index(jj),"
                         " dist,\n                                    lane_get(F, F_GAIN), ref_tab)\n",
                         "        u = rp * 0.0\n        sat = u != u\n")],
    "reference": [("            rpn, rvn = reference_state(t + Tm, dist, tseek)\n",
                   "            rpn, rvn = rp, rv\n")],
}


def build(one_lane: bool, seeks: int, names: list[str] | None = None) -> tuple[dict, tuple, int]:
    """Compile the variants ``names`` (all of :data:`VARIANTS` by default) into an engine's block.

    Returns the compiled kernels by name, the arguments that run a batch of ``seeks``
    benchmark seeks (8 tracks, 10 ms) through any of them, and the steps per seek.
    """
    src = textwrap.dedent(inspect.getsource(seek_loop_module.seek_loop.py_func)).split("\n", 1)[1]  # no decorator
    block = kernel._one_lane if one_lane else lanes._run_block
    sysm = SeekSystem.from_config()
    spec = SeekSpec.uniform(8.0, seeks, duration_s=0.01)
    cp, plant, loop = pack(sysm)
    tseek = np.asarray(sysm.seek_duration(spec.distance_tracks), dtype=float)
    steps = int(np.ceil(0.01 / sysm.design.model.Ts - 1e-9)) * sysm.design.model.r
    batch = make_batch(sysm, spec.distance_tracks * sysm.track_rad, tseek, np.full(seeks, steps, dtype=np.int64),
                       spec)
    inputs = Inputs(np.zeros((0, 2)), np.zeros(0), np.zeros(0))
    order = np.arange(seeks, dtype=np.int64)
    out = Outputs(np.zeros((seeks, 12)), np.zeros((0, 1, len(CHANNELS))), np.full(seeks, -1, dtype=np.int64))
    kernels = {}
    for name in VARIANTS if names is None else names:
        s = src
        for old, new in VARIANTS[name]:
            if old not in s:
                raise SystemExit(f"lane_ablation: the loop no longer has the line of {name!r}: {old.strip()}")
            s = s.replace(old, new)
        ns = dict(vars(seek_loop_module))
        exec(s, ns)  # noqa: S102 - the engine's own source, edited above
        g = dict(block.py_func.__globals__)
        g["seek_loop"] = numba.njit(nogil=True)(ns["seek_loop"])
        kernels[name] = numba.njit(nogil=True)(types.FunctionType(block.py_func.__code__, g, block.__name__))
        kernels[name](cp, plant, loop, batch, inputs, np.uint64(0), out, order[: lanes.LANES])
    return kernels, (cp, plant, loop, batch, inputs, np.uint64(0), out, order), steps


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=10)
    ap.add_argument("--seeks", type=int, default=1024)
    ap.add_argument("--one-lane", action="store_true", help="the scalar engine's block (one lane) instead")
    a = ap.parse_args()
    numba.set_num_threads(1)
    kernels, args, steps = build(a.one_lane, a.seeks)
    best = dict.fromkeys(kernels, np.inf)
    for _ in range(a.rounds):
        for name, k in kernels.items():
            c0 = time.process_time()
            k(*args)
            best[name] = min(best[name], (time.process_time() - c0) / (a.seeks * steps) * 1e9)
    print(f"{'scalar engine (one lane)' if a.one_lane else 'lane engine'}, one thread, {a.seeks} seeks x {steps} "
          f"steps, best of {a.rounds}: {best['full']:.2f} CPU ns per step")
    print(f"{'without':<26} {'ns/step':>8} {'its cost':>9}")
    for name, v in best.items():
        if name != "full":
            print(f"{name:<26} {v:>8.2f} {best['full'] - v:>9.2f}")


if __name__ == "__main__":
    main()
