"""Track following on the default drive: does the discontinuous term cost TMR?

The paper asks of its Fig. 7 whether the VSME's discontinuous term does harm at
5 kHz; vsme answers it where a servo engineer would, in track following (the head
held on a track under runout, vibration and noise), with the records run on the seek
engine (:mod:`vsme.simulate.follow_engine`: the discontinuous term, the quantisers,
the sliding pivot friction and the delay all in the loop).

The controllers, one design (``[estimator]`` / ``[regulator]``) each:

* ``conventional``: the conventional multi-rate estimator (``K = 0``, no integral);
* ``integral``: the VSME's integral observer without the discontinuous term
  (``[vsm] law = "none"``);
* ``eq41``: the VSME with Eq. 41 (``kappa = g |u|``, ``g`` = ``[vsm] gain_uncertainty``);
* ``eq42``: the VSME with Eq. 42 (``kappa = gamma |zhat|``, ``[vsm] gamma``).

The disturbances are the standard set
(:func:`~vsme.experiments.follow_disturbances.standard_disturbances`: the IEEJ
benchmark's runout, rotational and fan-induced vibration in physical units) on top of
the drive's own PES and torque noise. Every
controller runs the same records (``[reproduce] follow_records``, seeded by
``[reproduce] seed``) at every gain factor of ``[design_population]`` and both of its
temperatures. The cost of a discontinuous term is the ratio of its 3-sigma to the
integral observer's on the same records, minus one: paired, so its Student-t interval
is that of the per-record ratios. ``gamma_sweep`` runs Eq. 42 over
``[reproduce] gamma_grid`` at the nominal gain.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..config.loader import Config
from ..design.population import DesignPopulation
from ..simulate.follow import CaseResult, interval, run_follow
from ..simulate.follow_system import FollowSystem
from .context import Context
from .follow_disturbances import standard_disturbances

__all__ = ["CONTROLLERS", "follow_config", "run_track_following", "planned_runs", "paired_cost"]

#: ``(label, estimator, law)`` of the controllers compared.
CONTROLLERS = (("conventional", "conventional", "none"), ("integral", "vsme", "none"), ("eq41", "vsme", "eq41"),
               ("eq42", "vsme", "eq42"))


def _gains(ctx: Context) -> tuple[float, ...]:
    return tuple(float(g) for g in DesignPopulation.from_config(ctx.cfg).gain_factors)


def _temperatures(ctx: Context) -> tuple[str, ...]:
    return tuple(DesignPopulation.from_config(ctx.cfg).temperatures)


def _nominal(gains: tuple[float, ...]) -> int:
    """0-based index of the gain factor nearest 1."""
    return int(np.argmin([abs(math.log(g)) for g in gains]))


def follow_config(ctx: Context, gains: tuple[float, ...] | None = None) -> Config:
    """The configuration of the experiment: the drive of ``ctx`` under the standard
    disturbance set, one case per gain factor, the seek engine, the reproduction's
    records and seed."""
    gains = _gains(ctx) if gains is None else gains
    over = standard_disturbances(ctx.cfg)
    over["disturbance"] = {**over["disturbance"], "seed": int(ctx.seed), "generator": "vsme"}
    over["follow"] = {"records": int(ctx.sizes.follow_records), "engine": "seek"}
    over["cases"] = {"names": [f"gain {g:g}" for g in gains], "gain_factor": list(gains)}
    return ctx.cfg.with_overrides(**over)


def planned_runs(ctx: Context) -> int:
    """Progress steps of :func:`run_track_following` (one per call of the runner)."""
    return len(CONTROLLERS) * len(_temperatures(ctx)) + len(CONTROLLERS) + len(_temperatures(ctx)) * len(
        ctx.cfg.reproduce.gamma_grid)


def paired_cost(law: list[float], base: list[float]) -> dict[str, Any]:
    """The cost (%) of ``law``'s 3-sigma over ``base``'s on the same records: the mean
    of the per-record ratios minus one, with its 95 % Student-t interval (none for one
    record or a record that is not finite)."""
    r = np.asarray(law, dtype=float) / np.asarray(base, dtype=float)
    if r.size == 0 or not np.all(np.isfinite(r)):
        return {"cost_pct": None, "interval_pct": None}
    iv = interval(list(r))
    return {"cost_pct": 100.0 * (float(np.mean(r)) - 1.0),
            "interval_pct": None if iv is None else [100.0 * (iv[0] - 1.0), 100.0 * (iv[1] - 1.0)]}


def _cell(label: str, temp: str, gain: float, r: CaseResult) -> dict[str, Any]:
    d = r.as_dict()
    return {"controller": label, "temperature": temp, "gain_factor": gain, "status": d["status"],
            "three_sigma_pct": d["three_sigma_pct"], "interval_pct": d["interval_pct"],
            "three_sigma_pes_pct": d["three_sigma_pes_pct"], "peak_current_a": d["peak_current_a"],
            "rms_current_a": d["rms_current_a"], "record_three_sigma_pct": d["record_three_sigma_pct"]}


def run_track_following(ctx: Context) -> dict[str, Any]:
    """The experiment of the module docstring: the ``track_following`` entry of
    ``results.json`` (3-sigma in % of the track pitch, currents in A)."""
    ctx.progress.stage("track following")
    gains = _gains(ctx)
    temps = _temperatures(ctx)
    nom = _nominal(gains)
    cfg = follow_config(ctx, gains)
    vsm = ctx.cfg.vsm
    cells: list[dict[str, Any]] = []
    per: dict[tuple[str, str, float], list[float]] = {}
    seqs: dict[Any, Any] = {}  # every run draws the same records: once each
    for label, est, law in CONTROLLERS:
        for temp in temps:
            fs = FollowSystem.from_config(cfg, estimator=est, law=law, temperature=temp)
            for g, r in zip(gains, run_follow(fs, budget=False, sequences=seqs), strict=True):
                cells.append(_cell(label, temp, g, r))
                per[(label, temp, g)] = [x if r.status == "ok" else math.nan for x in r.record_three_sigma_pct]
            ctx.progress.step()
    costs = []
    for label in ("eq41", "eq42", "conventional"):
        for temp in temps:
            for g in gains:
                c = paired_cost(per[(label, temp, g)], per[("integral", temp, g)])
                costs.append({"controller": label, "temperature": temp, "gain_factor": g, **c})
    # the budget and the spectrum of each controller at the nominal gain, first temperature
    budget: dict[str, Any] = {}
    spectra: dict[str, Any] = {}
    for label, est, law in CONTROLLERS:
        fs = FollowSystem.from_config(cfg, estimator=est, law=law, temperature=temps[0])
        (r,) = run_follow(fs, [nom + 1], budget=True, spectrum=True, sequences=seqs)
        d = r.as_dict()
        budget[label] = d["budget"]
        spectra[label] = d.get("pes_spectrum")
        ctx.progress.step()
    sweep = []
    one = cfg.with_overrides(cases={"names": [f"gain {gains[nom]:g}"], "gain_factor": [gains[nom]]})
    for temp in temps:
        base = per[("integral", temp, gains[nom])]
        for gamma in ctx.cfg.reproduce.gamma_grid:
            fs = FollowSystem.from_config(one.with_overrides(vsm={"gamma": float(gamma)}), estimator="vsme",
                                          law="eq42", temperature=temp)
            (r,) = run_follow(fs, budget=False, sequences=seqs)
            rec = [x if r.status == "ok" else math.nan for x in r.record_three_sigma_pct]
            sweep.append({"temperature": temp, "gamma": float(gamma), "status": r.status,
                          "three_sigma_pct": r.as_dict()["three_sigma_pct"], **paired_cost(rec, base)})
            ctx.progress.step()
    fs0 = FollowSystem.from_config(cfg)
    worst = _worst(costs, "eq41")
    return {
        "engine": "seek", "records": int(ctx.sizes.follow_records), "duration_s": fs0.settings.duration_s,
        "settle_s": fs0.settings.settle_s, "seed": int(ctx.seed), "sources": list(fs0.disturbances.names),
        "gain_factors": list(gains), "temperatures": list(temps), "nominal_gain": gains[nom],
        "gain_uncertainty": float(vsm.gain_uncertainty), "gamma": float(vsm.gamma),
        "delta": float(vsm.delta), "lowpass_hz": float(vsm.lowpass_hz),
        "controllers": [c[0] for c in CONTROLLERS], "cells": cells, "costs": costs, "budget": budget,
        "spectrum": spectra, "gamma_sweep": sweep, "worst_eq41": worst, "worst_eq42": _worst(costs, "eq42"),
        "valid": all(c["status"] == "ok" for c in cells),
    }


def _worst(costs: list[dict[str, Any]], label: str) -> dict[str, Any] | None:
    """The cell where ``label`` costs most (its interval's upper end)."""
    mine = [c for c in costs if c["controller"] == label and c["cost_pct"] is not None]
    if not mine:
        return None
    return max(mine, key=lambda c: c["interval_pct"][1] if c["interval_pct"] else c["cost_pct"])
