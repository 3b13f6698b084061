"""Run every experiment of the paper's Section 3 and write the report.

:func:`run_reproduction` is the one call behind ``vsme reproduce``: it builds the
shared context, optionally recalibrates (:mod:`vsme.experiments.calibration`), runs
Figs. 4-12, judges the findings (:mod:`vsme.experiments.findings`) and writes
``results.json``, the figures and ``report.md`` / ``report.html`` into ``out``.
"""

from __future__ import annotations

import datetime as _dt
import json
import math
import platform
import time
from pathlib import Path
from typing import Any

import numpy as np

from .._errors import ParameterError
from .._paths import atomic_write
from .._version import __version__
from ..config.loader import Config, default_config
from ..design.core import Design
from ..report.figures import make_figures
from ..report.writer import write_reports
from ..simulate.controllers import use_controller
from . import calibration as calmod
from . import readings, robustness, track_following, tuning
from .ablation import run_ablation
from .context import Context, Progress, make_context, settings_dict
from .findings import PAPER, evaluate_findings
from .offset import run_offset
from .openloop import run_openloop
from .random_seeks import n_chunks, random_steps, run_random
from .seeks8 import run_seek8
from .sensitivity import run_sensitivity
from .sinusoid import run_noise_sweep, run_sinusoid
from .sinusoid_analysis import analyse_sinusoids
from .symptom import run_symptom

__all__ = ["run_reproduction", "to_jsonable", "REQUIRED_KEYS"]

#: Keys that ``results.json`` always has (section -> keys; ``"500"``/``"5000"`` share theirs).
REQUIRED_KEYS: dict[str, tuple[str, ...]] = {
    "sinusoid": ("500", "5000"),
    "sinusoid/500": ("nominal_rms_est_error", "conventional_rms_est_error", "vsme_rms_est_error",
                     "nominal_rms_position_error", "conventional_rms_position_error", "vsme_rms_position_error"),
    "open_loop": ("crossover_hz", "phase_margin_deg", "gain_margin_db"),
    "seek_8track": ("conventional_settle_s", "vsme_settle_s"),
    "random_seek": ("n", "conventional", "vsme"),
    "random_seek/conventional": ("off_track_probability", "ci95", "settle_s_median"),
    "paper": ("open_loop", "sinusoid", "seek_8track", "random_seek"),
    "track_following": ("cells", "costs", "budget", "spectrum", "gamma_sweep", "worst_eq41", "valid"),
}


def to_jsonable(x: Any) -> Any:
    """Nested data with numpy scalars/arrays as Python values and non-finite floats as None."""
    if isinstance(x, dict):
        return {str(k): to_jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [to_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return to_jsonable(x.tolist())
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        v = float(x)
        return v if math.isfinite(v) else None
    return x


def _design_summary(d: Design) -> dict[str, Any]:
    est, reg = d.estimator, d.regulator
    eig = d.closed_loop.eigenvalues
    return {"L_mr": [float(v) for v in est.L[0].ravel()], "K": float(est.K[0, 0]),
            "G": [float(v) for v in reg.G.ravel()], "G_from_riccati": bool(reg.from_riccati),
            "closed_loop_eigenvalues": [[float(z.real), float(z.imag)] for z in eig]}


def _configured(ctx: Context) -> tuple[dict[str, Any], dict[str, Any]]:
    """Without ``--recalibrate``: check the configured drive and VSME settings against
    the stored records."""
    chk = calmod.check_calibration(ctx, ctx.sizes.calibration_seeks)
    cal = {"mode": "configured", "check": chk, "record": calmod.CALIBRATION_RECORD,
           "drive": calmod.drive_snapshot(ctx.cfg),
           "drive_matches_record": calmod.CALIBRATION_RECORD.get("drive") == calmod.drive_snapshot(ctx.cfg)}
    d_rule, d_state = tuning.delta_rule(ctx)
    rec = tuning.TUNING_RECORD
    tun = {
        "mode": "configured",
        "record": rec,
        "delta": float(ctx.cfg.vsm.delta),
        "gamma": float(ctx.cfg.vsm.gamma),
        "reading": readings.vsm_fields(ctx.cfg.vsm),
        "delta_rule": d_rule,
        "delta_statement": d_state,
        "delta_follows_rule": bool(abs(d_rule - ctx.cfg.vsm.delta) <= 1e-12 + 1e-9 * abs(d_rule)),
        "matches_record": bool(rec)
        and rec.get("overrides", {}).get("vsm")
        == {"delta": float(ctx.cfg.vsm.delta), "gamma": float(ctx.cfg.vsm.gamma), **readings.vsm_fields(ctx.cfg.vsm)},
    }
    return cal, tun


def _recalibrated(ctx: Context) -> tuple[dict[str, Any], dict[str, Any], Context]:
    """``--recalibrate``: the drive on the conventional controller, then the VSME's settings."""
    rp = ctx.cfg.reproduce
    cal = calmod.calibrate_drive(ctx, seeks=ctx.sizes.calibration_seeks, maxiter=rp.calibration_maxiter,
                                 popsize=rp.calibration_popsize, seed=rp.calibration_seed, polish=rp.calibration_polish)
    cal["mode"] = "recalibrated"
    cal["drive"] = {**calmod.drive_snapshot(ctx.cfg), **cal["overrides"]}
    ctx = make_context(ctx.cfg.with_overrides(drive=cal["overrides"]), quick=ctx.quick, progress=ctx.progress)
    cal["check"] = calmod.check_calibration(ctx, ctx.sizes.calibration_seeks)
    tun = tuning.tune(ctx)
    ctx = make_context(ctx.cfg.with_overrides(**tun["overrides"]), quick=ctx.quick, progress=ctx.progress)
    rule = robustness.choose(ctx, ctx.sizes.robust_tuning_seeks)
    tun["robust_rule"] = rule
    ctx = make_context(ctx.cfg.with_overrides(seek={"reference_gain": rule["reference"]}, vsm=dict(rule["vsm"])),
                       quick=ctx.quick, progress=ctx.progress)
    return cal, tun, ctx


def run_reproduction(cfg: Config | None = None, *, out: str | Path = "out/reproduce", quick: bool = False,
                     recalibrate: bool = False, progress: bool = False, workers: int | None = None,
                     controller: str = "python") -> dict[str, Any]:
    """Run the paper's Section 3 on the simulated drive and write the report.

    Parameters
    ----------
    cfg : Config, optional
        Configuration (default: the preset).
    out : str or Path
        Output directory (created).
    quick : bool
        The ``quick_*`` sizes of ``[reproduce]``: same experiments, fewer seeks and
        shorter records.
    recalibrate : bool
        Redo the drive calibration (conventional controller only) and the VSME's tuning
        (delta rule, integral reading, gamma) before the experiments; otherwise the
        configured values are used and only checked.
    progress : bool
        Show the progress on stderr (:mod:`vsme._progress`: a bar on a terminal, a line
        every few seconds elsewhere) and say when the kernels are compiled (first run).
    workers : int, optional
        Worker processes of the sensitivity campaigns (default one per CPU; 1: this process).
    controller : {"python", "c-double", "c-float", "c-fixed"}
        The controller in every loop (:func:`vsme.simulate.controllers.use_controller`);
        cases a C controller cannot run (a measurement excitation, a 32-bit ADC) run on
        the Python one and are listed in ``meta.controller_fallbacks``.

    Returns
    -------
    dict
        The content of ``results.json``.
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ParameterError("out", f"{out} exists and is not a directory")
    out.mkdir(parents=True, exist_ok=True)
    cfg = default_config() if cfg is None else cfg
    t_start = time.perf_counter()
    bar = Progress(progress)
    from .._jit import kernels_cached
    from .._progress import announce_compilation

    announce_compilation(bar, kernels_cached())
    timing: dict[str, float] = {}

    def timed(name: str, fn: Any, *a: Any, **kw: Any) -> Any:
        t0 = time.perf_counter()
        r = fn(*a, **kw)
        timing[name] = time.perf_counter() - t0
        return r

    scope = use_controller(controller, fallback=True)
    fell_back = scope.__enter__()
    try:
        ctx = make_context(cfg, quick=quick, progress=bar)
        bar.add(planned_steps(ctx, recalibrate))
        if recalibrate:
            cal, tun, ctx = timed("calibration", _recalibrated, ctx)
        else:
            cal, tun = timed("calibration", _configured, ctx)
        ol, tr_ol = timed("open_loop", run_openloop, ctx)
        sn, tr_sn = timed("sinusoid", run_sinusoid, ctx)
        sn["noise_free"], _ = timed("sinusoid_noise_free", run_sinusoid, ctx, noise_free=True)
        sn["noise_sweep"] = timed("sinusoid_noise_sweep", run_noise_sweep, ctx)
        sa = timed("sinusoid_analysis", analyse_sinusoids, ctx, sn)
        s8, tr_s8 = timed("seek_8track", run_seek8, ctx)
        sy, tr_sy = timed("symptom", run_symptom, ctx)
        rs, tr_rs = timed("random_seek", run_random, ctx)
        ev = timed("every_seek", readings.evaluate_every_seek, ctx, ctx.sizes.every_seek_seeks)
        ab = timed("ablation", run_ablation, ctx)
        of = timed("offset", run_offset, ctx)
        se = timed("sensitivity", run_sensitivity, ctx, out, workers=workers)
        conv, vs = ctx.controller("conventional"), ctx.controller("vsme", str(ctx.cfg.vsm.law))
        first = int(ctx.cfg.reproduce.evaluation_first_id)
        rb = timed("robustness", robustness.robustness_matrix, ctx, conv, vs, ctx.sizes.robustness_seeks, first)
        rc = timed("release_curve", robustness.release_curve, ctx, conv, vs, ctx.sizes.release_curve_seeks, first)
        tf = timed("track_following", track_following.run_track_following, ctx)
    finally:
        bar.close()
        scope.__exit__(None, None, None)
    results: dict[str, Any] = {
        "sinusoid": sn,
        "sinusoid_analysis": sa,
        "open_loop": ol,
        "seek_8track": s8,
        "symptom": sy,
        "random_seek": rs,
        "every_seek": ev,
        "ablation": ab,
        "offset": of,
        "sensitivity": se,
        "robustness": rb,
        "release_curve": rc,
        "track_following": tf,
        "robust_rule": _robust_rule(ctx, tun),
        "calibration": cal,
        "tuning": tun,
        "design": _design_summary(ctx.design),
        "paper": PAPER,
        "seek_settings": settings_dict(ctx.settings),
        "drive": calmod.drive_snapshot(ctx.cfg),
        "used": {
            "special_scale": ctx.special_scale,
            "gamma": float(ctx.cfg.vsm.gamma),
            "delta": float(ctx.cfg.vsm.delta),
            "lowpass_hz": float(ctx.cfg.vsm.lowpass_hz),
            "gain_uncertainty": float(ctx.cfg.vsm.gain_uncertainty),
            **readings.vsm_fields(ctx.cfg.vsm),
            "disturbance_compensation": bool(ctx.cfg.regulator.disturbance_compensation),
            "law": str(ctx.cfg.vsm.law),
            "reference_gain": str(ctx.cfg.seek.reference_gain),
            "calibration_error": float(ctx.cfg.seek.calibration_error),
            "current_margin": float(ctx.cfg.seek.current_margin),
        },
        "populations": _populations(rs, ev, se, ctx),
        "sets": {
            name: {"first_id": int(first), "n": int(n)}
            for name, first, n in (
                ("calibration", ctx.cfg.reproduce.calibration_first_id, ctx.sizes.calibration_seeks),
                ("tuning", ctx.cfg.reproduce.tuning_first_id, max(ctx.sizes.tuning_seeks, ctx.sizes.readings_seeks)),
                (
                    "evaluation",
                    ctx.cfg.reproduce.evaluation_first_id,
                    max(ctx.sizes.random_seeks, ctx.sizes.every_seek_seeks, ctx.sizes.ablation_seeks),
                ),
            )
        },
    }
    results["findings"] = [f.as_dict() for f in evaluate_findings(results)]
    results["meta"] = _meta(ctx, cfg, quick, recalibrate, timing, time.perf_counter() - t_start)
    results["meta"]["controller"] = controller
    results["meta"]["controller_fallbacks"] = list(fell_back)
    results = to_jsonable(results)
    traces = {"open_loop": tr_ol, "sinusoid": tr_sn, "seek_8track": tr_s8, "symptom": tr_sy, "random_seek": tr_rs}
    figs = make_figures(traces, results, out)
    results["figures"] = [dict(f) for f in figs]
    results["meta"]["elapsed_s"] = time.perf_counter() - t_start
    text = (json.dumps(results, indent=1, allow_nan=False) + "\n").encode("utf-8")
    atomic_write(out / "results.json", lambda fh: fh.write(text), "--out")
    write_reports(results, out)
    return results


def _robust_rule(ctx: Context, tun: dict[str, Any]) -> dict[str, Any]:
    """The population rule, what it chose (this run's with ``--recalibrate``, else the
    record) and whether the configuration is its choice."""
    rule = tun.get("robust_rule")
    if rule is not None:
        rec = {"reference": rule["reference"], "integral_choice": rule["chosen"],
               "integral_release_s": rule["vsm"].get("integral_release_s"),
               "plateau": rule["how"].get("plateau") or [], "set": rule["set"],
               "references": {k: {"worst_conventional": v["worst_conventional"], "worst_cell": v["worst_cell"],
                                  "conventional_failures": v["conventional_failures"],
                                  "settle_median_ms": {d: x * 1e3 for d, x in v["settle_median_s"].items()}}
                              for k, v in rule["references"].items()},
               "integral": {k: (v["failures"], v["worst"], v["passes"]) for k, v in rule["integral"].items()}}
    else:
        rec = dict(robustness.ROBUST_RECORD)
    vsm = robustness.INTEGRAL_CANDIDATES.get(str(rec.get("integral_choice")), {})
    matches = (str(ctx.cfg.seek.reference_gain) == str(robustness.REFERENCES[str(rec["reference"])]["reference_gain"])
               and all(abs(float(ctx.cfg.vsm[k]) - float(v)) <= 1e-12 for k, v in vsm.items()))
    return {"rule": robustness.RULE, "record": rec, "recalibrated": rule is not None, "matches_config": matches}


def planned_steps(ctx: Context, recal: bool) -> int:
    """Progress steps of a run (the bar grows if more come)."""
    rp = ctx.cfg.reproduce
    n = random_steps(ctx) + 6 + 6 + 6 * 3 + 2 + 2 + 2 + 2
    n += 8 * n_chunks(ctx.sizes.every_seek_seeks) + 2 * 8 * n_chunks(ctx.sizes.ablation_seeks) + 8 + 1 + 2
    n += 2 * n_chunks(ctx.sizes.calibration_seeks) + 1
    n += 2 * len({1.0, *map(float, rp.sensitivity_damping)})
    n += track_following.planned_runs(ctx)
    cells = len(robustness.cells(ctx))
    n += 2 * cells + cells * (1 + sum(1 for k in robustness.INTEGRAL_CANDIDATES if k.startswith("release_")))
    if recal:
        n += 2 + 2 * 3 * (cells + 2) + len(robustness.INTEGRAL_CANDIDATES) * (cells + 2)
        n += (rp.calibration_maxiter + 1) * rp.calibration_popsize * len(calmod.PARAMETERS) + rp.calibration_polish
        n += 4 * len(readings.READINGS) * n_chunks(ctx.sizes.readings_seeks) + len(rp.gamma_grid) * n_chunks(
            ctx.sizes.tuning_seeks)
    return n


def _populations(rs: dict[str, Any], ev: dict[str, Any], se: dict[str, Any], ctx: Context) -> list[dict[str, Any]]:
    """The distance distribution (and the rest) of every seek population of the run."""
    rp = ctx.cfg.reproduce
    return [
        {"name": "random seeks (Figs. 11-12)", "set": rs["set"], **rs["population"]},
        {"name": "every seek: log-uniform, both temperatures", "set": ev["set"], **ev["population"]},
        {"name": "sensitivity map", "seeks": se["seeks"], "distance": "uniform", "distance_min": 1.0,
         "distance_max": float(ctx.drive.stroke_tracks), "friction_level": list(rp.sensitivity_friction),
         "gain_factor": list(rp.sensitivity_gain), "temperature": "normal"},
        *({"name": f"sensitivity map, lowest mode's damping x{d['factor']:g}", "seeks": d["seeks"],
           "distance": "uniform", "distance_min": 1.0, "distance_max": float(ctx.drive.stroke_tracks),
           "friction_level": list(rp.sensitivity_friction), "gain_factor": list(rp.sensitivity_gain),
           "temperature": "normal", "mode_hz": d["mode_hz"], "damping": d["damping"]} for d in se.get("damping", [])),
    ]


def _meta(
    ctx: Context, cfg: Config, quick: bool, recal: bool, timing: dict[str, float], elapsed: float
) -> dict[str, Any]:
    import matplotlib
    import numba
    import scipy

    return {"vsme_version": __version__, "created": _dt.datetime.now().isoformat(timespec="seconds"),
            "quick": quick, "recalibrated": recal, "config_source": cfg.source, "config_overrides": cfg.overrides,
            "seed": ctx.seed, "sizes": dict(ctx.sizes.__dict__), "timing_s": timing, "elapsed_s": elapsed,
            "python": platform.python_version(), "numpy": np.__version__, "scipy": scipy.__version__,
            "numba": numba.__version__, "matplotlib": matplotlib.__version__, "machine": platform.machine()}
