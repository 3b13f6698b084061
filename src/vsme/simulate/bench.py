"""The standard benchmark workload (``vsme bench``).

Workload: 10,000 seeks of 8 tracks, 10 ms each at the 45 kHz control rate
(450 controller steps per seek), on the default drive model (all resonance modes,
20 us delay, DAC and PES quantisers, PES and torque noise, pivot friction), VSME with
the Eq. 41 law. Reported: wall time per controller step per core
(``wall * cores / steps``) of the lane engine (the one campaigns use) and of the scalar
engine, run in alternation on the same batch, and their CPU time per step (the
process's CPU time over the steps: on a shared machine it leaves out the time the
engine waited for a core); the roofline (floating-point operations per step counted by
construction, GFLOP/s per core from the CPU time per step, the core's measured peak
and the fraction of it, the time the random numbers and the divisions take); and how
many times faster one seek is in the lane engine than the same closed loop run by
python-control's ``input_output_response``
(a discrete ``nlsys``): ``python_control_ratio`` with an update function running the
engine's plant and controller source as plain Python (how python-control runs a
user's loop), and ``python_control_compiled_kernels_ratio`` with an update function
calling the compiled kernels (python-control's own per-step overhead, its best case).
Both are measured side by side in one run, best of the repeats.

The same workload also runs with the generated C in the loop (``c_double_ns_per_step``,
``c_fixed_ns_per_step``: :mod:`vsme.simulate.controllers`, compiled before the timing),
and ``operations_per_step`` gives the arithmetic per control update of each generated
precision (multiplies, adds, divides; :class:`vsme.codegen.c_text.OpCount`).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._simd import LANES
from ..codegen.spec import PRECISIONS
from ..plant.kernels import advance_period, advance_period_modal
from ..runtime.kernel import reference_state
from ..runtime.kernel import step as step_nb
from ..runtime.params import S_MODE, new_state
from ..runtime.reference import profile
from .controllers import generated
from .rng import STREAM_NOISE, normal_pair_np, seek_key
from .seeks import SeekSpec, recorded_seek, simulate_seeks
from .system import SeekSystem

__all__ = ["run_bench", "python_control_loop", "NS_PER_STEP_TARGET", "TARGET_PEAK_GFLOPS",
           "PYTHON_CONTROL_RATIO_TARGET", "step_target_ns", "roofline_floors"]

#: The benchmark's target: CPU nanoseconds per controller step (process CPU time / steps, so
#: that a wait for a core on a shared machine does not count) of the engine campaigns use, on
#: a core whose measured peak is :data:`TARGET_PEAK_GFLOPS`.
NS_PER_STEP_TARGET = 12.0
#: The peak of the machine :data:`NS_PER_STEP_TARGET` was set on, as the issue that set it
#: measured it: 56 GFLOP/s per core for the engine's own arithmetic, a multiply and an add
#: per lane (the flop floor of 255.5 flops per step at 56 GFLOP/s was 4.6 ns), which
#: :func:`vsme.simulate.roofline.peak_gflops` measures with ``fused=False``. On another
#: machine, or on this one on another day, the target scales with the peak measured there
#: (:func:`step_target_ns`).
TARGET_PEAK_GFLOPS = 56.0
#: The least ratio of python-control's time per seek to the engine's (a ratio of two
#: timings on the same machine: not scaled).
PYTHON_CONTROL_RATIO_TARGET = 500.0
#: The engines the benchmark times side by side (:data:`vsme.simulate.seeks.ENGINES`).
ENGINES = ("lanes", "scalar")


def python_control_loop(
    system: SeekSystem | None = None,
    distance_tracks: float = 8.0,
    duration_s: float = 0.01,
    seek_id: int = 0,
    seed: int = 0,
    compiled: bool = False,
) -> tuple[Any, Any, Any, dict[str, Any]]:
    """The closed loop of one seek as a python-control discrete ``nlsys`` (dt = Tm).

    State: plant (n_p), Maxwell-slip elements (N), controller state, DAC history.
    The update function runs the engine's own plant and controller code: as plain
    Python (the functions' ``py_func``, what a python-control user's update function
    is) or, with ``compiled``, calling the compiled kernels (python-control's own
    overhead only). Returns ``(sys, x0, timepts, meta)``.
    """
    import control

    sysm = SeekSystem.from_config() if system is None else system
    d, dm = sysm.design, sysm.drive
    cp = sysm.params
    plan = sysm.plan
    slip_k, slip_cap, fscale, visc = dm.friction_arrays()
    Tm, r, track = d.model.Tm, d.model.r, dm.track_rad
    dist = distance_tracks * track
    tseek = float(sysm.seek_duration(distance_tracks))
    n_upd = int(np.ceil(duration_s / d.model.Ts - 1e-9)) * r
    n_p, N, n_c = plan.C.size, slip_k.size, d.model.n
    ncs = new_state(n_c, n_notch=len(d.notches)).size
    H = int(plan.d) + 2
    # frame k: normal pair k of the seek's noise stream (cosine: PES, sine: torque)
    zp, zt = normal_pair_np(seek_key(seed, seek_id, STREAM_NOISE), np.arange(n_upd // r + 1))
    pes_noise = zp * dm.pes_noise_tracks
    trq_noise = zt * dm.torque_noise_a
    step: Any = step_nb if compiled else step_nb.py_func
    modal = bool(plan.block2)
    plant_fn: Any = advance_period_modal if modal else advance_period
    plant_fn = plant_fn if compiled else plant_fn.py_func
    s_x, s_slip = slice(0, n_p), slice(n_p, n_p + N)
    s_cs, s_hist = slice(n_p + N, n_p + N + ncs), slice(n_p + N + ncs, n_p + N + ncs + H)
    i_y = n_p + N + ncs + H
    nx = i_y + 1
    work = np.empty(n_p)
    lsb = dm.pes_lsb_tracks

    def mj(t: float) -> tuple[float, float]:
        if compiled:
            return reference_state(t, dist, tseek)
        if t <= 0.0:
            return 0.0, 0.0
        if t >= tseek:
            return dist, 0.0
        return profile(t / tseek, dist, tseek)

    def upd(t: float, X: np.ndarray, u_in: np.ndarray, params: dict[str, Any]) -> np.ndarray:  # noqa: ARG001  (nlsys's signature)
        X = X.copy()
        j = int(round(t / Tm))
        i = j % r
        x = X[s_x]
        slip = X[s_slip]
        cs = X[s_cs]
        hist = X[s_hist]
        if i == 0:
            yt = float(plan.C @ x) / track + pes_noise[j // r]
            X[i_y] = np.floor(yt / lsb + 0.5) * lsb * track
        rp, rv = mj(t)
        rpn, rvn = mj(t + Tm)
        cs[S_MODE] = 1.0 if t < tseek else 0.0  # seek mode while the reference moves
        u, _ = step(cp, cs, i, X[i_y], rp, rv, rpn, rvn)
        hist[j % H] = u
        u_late = hist[(j - plan.d) % H] if j - plan.d >= 0 else 0.0
        u_early = hist[(j - plan.d - 1) % H] if j - plan.d - 1 >= 0 else 0.0
        trq = dm.bias_current_a + trq_noise[j // r]
        if modal:
            plant_fn(x, slip, u_early, u_late, dm.gain_factor, trq, plan.modal_coef, plan.nsteps, slip_k, slip_cap,
                     fscale, visc)
        else:
            plant_fn(x, slip, u_early, u_late, dm.gain_factor, trq, plan.Ad, plan.Bd, plan.nsteps, slip_k, slip_cap,
                     fscale, visc, work, False)
        X[s_x] = x
        X[s_slip] = slip
        X[s_cs] = cs
        X[s_hist] = hist
        return X

    sys = control.nlsys(upd, lambda _t, X, _u, _p: X[:n_p], inputs=1, outputs=n_p, states=nx, dt=Tm, name="vsme_loop")
    timepts = np.arange(n_upd + 1) * Tm
    x0 = np.zeros(nx)
    return sys, x0, timepts, {"plan": plan, "track": track, "dist": dist, "n_upd": n_upd}


def _identical(a: dict[str, NDArray[Any]], b: dict[str, NDArray[Any]]) -> bool:
    """Every metric of every seek equal, bit for bit."""
    return all(np.array_equal(np.asarray(a[k]).view(np.uint8), np.asarray(b[k]).view(np.uint8)) for k in a)


def step_target_ns(peak_gflops: float) -> float:
    """The ns-per-step target on a core of measured peak ``peak_gflops``: :data:`NS_PER_STEP_TARGET`
    times :data:`TARGET_PEAK_GFLOPS` / ``peak_gflops`` (a core of half the peak may take twice
    as long per step)."""
    if not np.isfinite(peak_gflops) or peak_gflops <= 0.0:
        return float("nan")
    return NS_PER_STEP_TARGET * TARGET_PEAK_GFLOPS / float(peak_gflops)


def roofline_floors(total: dict[str, float], peak_mul_add_gflops: float, division_ns: float) -> dict[str, float]:
    """The floors of one control update on one core, in ns per step per lane.

    ``flop_floor_ns_per_step``: every flop (additions, subtractions, multiplications,
    divisions, square roots) at the core's multiply-plus-add peak, the ceiling of code
    that may not contract. ``op_floor_ns_per_step``: every floating-point lane operation
    (the flops other than divisions and square roots, and the comparisons, ``abs``,
    negations and floors) at that peak, plus the divisions and square roots at their own
    measured throughput (``division_floor_ns_per_step``, included).
    """
    flops, div, other = total["flops"], total["divisions"], total["other"]
    per_ns = peak_mul_add_gflops  # operations per ns per core
    div_floor = div * division_ns
    return {"flop_floor_ns_per_step": flops / per_ns,
            "op_floor_ns_per_step": (flops - div + other) / per_ns + div_floor,
            "division_floor_ns_per_step": div_floor}


def _silent(stage: str) -> None:
    """The default progress callback of :func:`run_bench`: says nothing."""


def run_bench(n_seeks: int = 10_000, duration_s: float = 0.01, distance_tracks: float = 8.0, repeats: int = 3,
              pc_repeats: int = 3, asm: bool = True, progress: Callable[[str], None] = _silent) -> dict[str, Any]:
    """Run the standard workload; returns the figures ``vsme bench --json`` prints.

    ``progress`` is called with the name of each stage as it starts (the command prints
    it, :mod:`vsme.cli.bench_cmd`). The targets are judged against this machine's measured
    peak (:func:`step_target_ns`).

    The lane and the scalar engine run the same batch in alternation, ``repeats``
    times each (best kept), and must give identical metrics. The roofline: operations
    per control update counted by construction (:func:`vsme.simulate.opcount.step_ops`),
    the core's peak measured by :mod:`vsme.simulate.roofline`, and, with ``asm``, the
    lane kernel's instructions by register width.
    """
    import control
    import numba

    from .opcount import step_ops
    from .roofline import division_ns, lane_asm_summary, peak_gflops, rng_ns_per_update

    sysm = SeekSystem.from_config()
    d = sysm.design
    spec = SeekSpec.uniform(distance_tracks, n_seeks, duration_s=duration_s)
    t0 = time.perf_counter()
    progress("compiling the engines (or loading them from the cache)")
    for eng in ENGINES:
        simulate_seeks(spec.take(slice(0, 2)), sysm, engine=eng)  # compile or load the cache
    t_warm = time.perf_counter() - t0
    walls: dict[str, list[float]] = {eng: [] for eng in ENGINES}
    cpus: dict[str, list[float]] = {eng: [] for eng in ENGINES}
    res = {}
    for rep in range(repeats):
        for eng in ENGINES:
            progress(f"timing the {eng} engine, repeat {rep + 1} of {repeats}")
            t0, c0 = time.perf_counter(), time.process_time()
            res[eng] = simulate_seeks(spec, sysm, engine=eng)
            walls[eng].append(time.perf_counter() - t0)
            cpus[eng].append(time.process_time() - c0)
    cores = numba.get_num_threads()
    r = d.model.r
    steps_per_seek = int(np.ceil(duration_s / d.model.Ts - 1e-9)) * r
    total_steps = steps_per_seek * n_seeks
    ns = {eng: min(walls[eng]) * cores / total_steps * 1e9 for eng in ENGINES}
    cpu_ns = {eng: min(cpus[eng]) / total_steps * 1e9 for eng in ENGINES}
    wall = min(walls["lanes"])
    engine_per_seek = wall / n_seeks
    ops = step_ops(sysm, distance_tracks, duration_s)
    flops = ops["total"]["flops"]
    progress("measuring the roofline (peak, random numbers, divisions)")
    peak = peak_gflops(fused=True)
    peak_mul_add = peak_gflops(fused=False)
    rng_ns = rng_ns_per_update(steps_per_seek, r)
    scalar_rng_ns = rng_ns_per_update(steps_per_seek, r, lanes=False)
    div_ns = division_ns()
    floors = roofline_floors(ops["total"], peak_mul_add, div_ns)
    # python-control, same loop, one seek: plain-Python update function, and calling
    # the compiled kernels
    pc = {}
    for compiled in (False, True):
        progress(f"python-control, update function {'calling the compiled kernels' if compiled else 'in Python'}")
        sys, x0, tp, meta = python_control_loop(sysm, duration_s=duration_s, distance_tracks=distance_tracks,
                                                compiled=compiled)
        control.input_output_response(sys, tp[:4], 0.0, x0)  # warm the kernels' dispatch
        pcw = []
        for _ in range(pc_repeats):
            t0 = time.perf_counter()
            resp = control.input_output_response(sys, tp, 0.0, x0)
            pcw.append(time.perf_counter() - t0)
        # the engine reports the error at the last update, before its plant advance
        pc[compiled] = (min(pcw), float(meta["plan"].C @ resp.outputs[:, -2]) / meta["track"])
    c_ns = {}
    for kind in ("c-double", "c-fixed"):
        progress(f"generated C in the loop ({kind}): generating, compiling, timing")
        simulate_seeks(spec.take(slice(0, 2)), sysm, controller=kind)  # generate, compile and load
        cw = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            simulate_seeks(spec, sysm, controller=kind)
            cw.append(time.perf_counter() - t0)
        c_ns[kind] = min(cw) * cores / total_steps * 1e9
    c_ops = {p: generated(sysm, p, f"vsme_{p}", simulate=recorded_seek).ops.per_update(r) for p in PRECISIONS}
    pc_wall, y_pc = pc[False]
    pc_wall_c, y_pc_c = pc[True]
    y_eng = float(res["lanes"].metrics["final_error_tracks"][0]) + distance_tracks
    # GFLOP/s of a core while it runs the engine: the CPU time per step, as the peak probe is timed
    gflops = {eng: flops / cpu_ns[eng] for eng in ENGINES}
    asm_summary = None
    if asm:
        progress("counting the lane kernel's packed instructions (a fresh compile)")
        asm_summary = lane_asm_summary(sysm)
    target_ns = step_target_ns(peak_mul_add)
    return {
        "workload": {
            "seeks": n_seeks,
            "distance_tracks": distance_tracks,
            "duration_s": duration_s,
            "control_rate_hz": 1.0 / d.model.Tm,
            "steps_per_seek": steps_per_seek,
            "drive": "default: rigid body + all resonance modes, 20 us delay, 12-bit DAC, 14-bit PES, noise, pivot "
            "friction",
            "estimator": "vsme, Eq. 41 law",
        },
        "cores": cores,
        "lanes": LANES,
        "engine": "lanes",
        "engine_wall_s": wall,
        "engine_wall_all_s": walls["lanes"],
        "scalar_engine_wall_s": min(walls["scalar"]),
        "scalar_engine_wall_all_s": walls["scalar"],
        "engines_identical": _identical(res["lanes"].metrics, res["scalar"].metrics),
        "warmup_s": t_warm,
        "ns_per_step": ns["lanes"],
        "scalar_ns_per_step": ns["scalar"],
        "cpu_ns_per_step": cpu_ns["lanes"],
        "scalar_cpu_ns_per_step": cpu_ns["scalar"],
        "speedup": ns["scalar"] / ns["lanes"],
        "flops_per_step": flops,
        "ops_per_step": ops,
        "gflops_per_core": gflops["lanes"],
        "scalar_gflops_per_core": gflops["scalar"],
        "peak_gflops_per_core": peak,
        "peak_mul_add_gflops_per_core": peak_mul_add,
        "fraction_of_peak": gflops["lanes"] / peak,
        "scalar_fraction_of_peak": gflops["scalar"] / peak,
        "rng_ns_per_step": rng_ns,
        "scalar_rng_ns_per_step": scalar_rng_ns,
        **floors,
        "division_ns": div_ns,
        "divisions_ns_per_step": div_ns * ops["total"]["divisions"],
        "lane_kernel_asm": asm_summary,
        "engine_s_per_seek": engine_per_seek,
        "python_control_s_per_seek": pc_wall,
        "python_control_ratio": pc_wall / engine_per_seek,
        "python_control_final_position_tracks": y_pc,
        "python_control_compiled_kernels_s_per_seek": pc_wall_c,
        "python_control_compiled_kernels_ratio": pc_wall_c / engine_per_seek,
        "python_control_compiled_kernels_final_position_tracks": y_pc_c,
        "engine_final_position_tracks": y_eng,
        "c_double_ns_per_step": c_ns["c-double"],
        "c_fixed_ns_per_step": c_ns["c-fixed"],
        "operations_per_step": c_ops,
        "targets": {"ns_per_step_max": target_ns, "ns_per_step_max_at_reference_peak": NS_PER_STEP_TARGET,
                    "reference_peak_gflops_per_core": TARGET_PEAK_GFLOPS,
                    "python_control_ratio_min": PYTHON_CONTROL_RATIO_TARGET},
        "meets_targets": bool(cpu_ns["lanes"] <= target_ns
                              and pc_wall / engine_per_seek >= PYTHON_CONTROL_RATIO_TARGET),
    }
