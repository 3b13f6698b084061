"""The report section on track following: does the discontinuous term cost TMR?

Plain data of ``results.json`` in (``track_following``), text out; no upward imports.
"""

from __future__ import annotations

from typing import Any

from .document import Document
from .follow_figures import CONTROLLER_LABELS
from .text import figs

__all__ = ["follow_sections", "follow_answer"]


def _iv(v: float | None, iv: list[float] | None, unit: str = "%") -> str:
    if v is None:
        return "-"
    return f"{v:+.1f} {unit}" + ("" if not iv else f" [{iv[0]:+.1f}, {iv[1]:+.1f}]")


def _sig(c: dict[str, Any]) -> str:
    if c["three_sigma_pct"] is None:
        return c["status"]
    iv = c["interval_pct"]
    return f"{c['three_sigma_pct']:.2f}" + ("" if not iv else f" [{iv[0]:.2f}, {iv[1]:.2f}]")


def _cost(tf: dict[str, Any], label: str, temp: str, gain: float) -> dict[str, Any] | None:
    return next((c for c in tf["costs"] if c["controller"] == label and c["temperature"] == temp
                 and c["gain_factor"] == gain), None)


def follow_answer(tf: dict[str, Any]) -> str:
    """The answer in one paragraph, from the numbers."""
    t0, g0 = tf["temperatures"][0], tf["nominal_gain"]
    parts = []
    c41 = _cost(tf, "eq41", t0, g0)
    vals = [c["cost_pct"] for c in tf["costs"] if c["controller"] == "eq41" and c["cost_pct"] is not None]
    if c41 is not None and vals:
        w = tf["worst_eq41"]
        parts.append(
            f"Eq. 41 (g = {tf['gain_uncertainty']:g}) changes the 3-sigma head position error by "
            f"{_iv(c41['cost_pct'], c41['interval_pct'])} at VCM gain {g0:g}, {t0} temperature, and by "
            f"{min(vals):+.1f} to {max(vals):+.1f} % across the population's gains and temperatures; the worst "
            f"cell is gain {w['gain_factor']:g}, {w['temperature']} ({_iv(w['cost_pct'], w['interval_pct'])}).")
    sweep = [s for s in tf["gamma_sweep"] if s["cost_pct"] is not None and s["gamma"] > 0]
    if sweep:
        lo = min(sweep, key=lambda s: s["cost_pct"])
        hi = max(sweep, key=lambda s: s["cost_pct"])
        parts.append(
            f"Eq. 42 with the configured gamma = {tf['gamma']:g}"
            + (" has no discontinuous term at all (kappa = 0: the integral observer itself)"
               if tf["gamma"] == 0 else "")
            + f"; over gamma of `[reproduce] gamma_grid` its change ranges from "
              f"{_iv(lo['cost_pct'], lo['interval_pct'])} (gamma {lo['gamma']:g}, {lo['temperature']}) to "
              f"{_iv(hi['cost_pct'], hi['interval_pct'])} (gamma {hi['gamma']:g}, {hi['temperature']}).")
    cc = [c for c in tf["costs"] if c["controller"] == "conventional" and c["cost_pct"] is not None]
    if cc:
        a = min(cc, key=lambda c: c["gain_factor"])
        b = max(cc, key=lambda c: c["gain_factor"])
        parts.append(
            f"For scale, the conventional estimator against the integral observer: "
            f"{_iv(a['cost_pct'], a['interval_pct'])} at gain {a['gain_factor']:g} and "
            f"{_iv(b['cost_pct'], b['interval_pct'])} at gain {b['gain_factor']:g} ({a['temperature']}).")
    if not tf["valid"]:
        parts.append("Some cells saturated or diverged (marked in the table); they give no 3-sigma.")
    return " ".join(parts)


def follow_sections(doc: Document, res: dict[str, Any]) -> None:
    """Append the track-following section (nothing when the run had none)."""
    tf = res.get("track_following")
    if not tf:
        return
    doc.h(1, "Track following: does the discontinuous term cost TMR?")
    doc.p(
        "The paper asks of its Fig. 7 whether the discontinuous term does harm at 5 kHz. Here the head is held on "
        f"a track for {tf['duration_s']:g} s (the first {tf['settle_s']:g} s dropped) under the standard disturbance "
        f"set ({', '.join(s.replace('_', ' ') for s in tf['sources'])}: the IEEJ benchmark's runout, rotational and "
        "fan-induced vibration in physical units, and the drive's own PES and torque noise), "
        f"{tf['records']} records per cell, seed {tf['seed']}, every controller on the same records, on the seek "
        "engine (`vsme follow`, `[follow] engine = \"seek\"`): the discontinuous term, the DAC and PES quantisers, "
        "the sliding pivot friction and the delay are in the loop. Costs are paired: the mean of the per-record "
        "ratios to the integral observer's 3-sigma, minus one, with its Student-t 95 % interval. "
        f"delta = {tf['delta']:g} tracks, low-pass {tf['lowpass_hz']:g} Hz."
    )
    doc.p("**Answer.** " + follow_answer(tf))
    gains = tf["gain_factors"]
    rows = []
    for label in tf["controllers"]:
        for temp in tf["temperatures"]:
            cells = {c["gain_factor"]: c for c in tf["cells"] if c["controller"] == label and c["temperature"] == temp}
            rows.append([CONTROLLER_LABELS.get(label, label), temp] + [_sig(cells[g]) for g in gains])
    doc.table(["controller", "temperature"] + [f"gain {g:g}: 3-sigma % [95 %]" for g in gains], rows)
    rows = []
    for label in ("eq41", "eq42", "conventional"):
        for temp in tf["temperatures"]:
            row = [CONTROLLER_LABELS.get(label, label), temp]
            for g in gains:
                c = _cost(tf, label, temp, g)
                row.append("-" if c is None else _iv(c["cost_pct"], c["interval_pct"]))
            rows.append(row)
    doc.table(["against the integral observer", "temperature"] + [f"gain {g:g}" for g in gains], rows)
    labels = [c for c in tf["controllers"] if tf["budget"].get(c)]
    if labels:
        names = list(tf["budget"][labels[0]])
        rows = []
        for n in names:
            row = [n.replace("_", " ")]
            for label in labels:
                b = tf["budget"][label].get(n) or {}
                s, a = b.get("simulated_pct"), b.get("analytic_pct")
                row.append(("-" if s is None else f"{s:.2f}") + " / " + ("-" if a is None else f"{a:.2f}"))
            rows.append(row)
        doc.p(f"The budget at gain {tf['nominal_gain']:g}, {tf['temperatures'][0]} temperature: each source alone "
              "(3-sigma %, simulated on the seek engine with exact converters / analytic on the linear loop); the "
              "quantisers' share is the whole record against the same sequences with exact converters, measured "
              "only (at a few LSB their error is not white noise).")
        doc.table(["source"] + [CONTROLLER_LABELS.get(x, x) for x in labels], rows)
    figs(doc, res, "track_following")
