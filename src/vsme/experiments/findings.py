"""The paper's numbers and findings, and the rule by which each finding is judged.

:data:`PAPER` holds what Ohno & Horowitz (2005) print, with the section or figure it
comes from; :func:`evaluate_findings` turns a run's results into a list of findings,
each with the paper's claim, the criterion used here (fixed before the run, stated in
the report), the measured numbers, a verdict and a **role**: ``"calibration"`` when the
drive was fitted to it (what the paper reports of the conventional controller and the
drive, :mod:`vsme.experiments.calibration`), ``"prediction"`` otherwise (every finding
about the VSME, measured on seek ids the calibration and tuning never saw).

Tolerances: "about X" is read as within +-30 % of X; "near 1 kHz" as within a factor
1.5; "does no harm" as at most 10 % worse; "stays near nominal" as recovering at least
half of the conventional controller's excess over nominal, the excess itself being at
least 10 % of nominal; "well below" as at most half, with the 95 % intervals apart (the
VSME's upper bound below half the conventional lower bound).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace
from typing import Any

__all__ = ["PAPER", "Finding", "evaluate_findings", "ABOUT", "NEAR_FACTOR", "HARM", "EXCESS_MIN", "RECOVER",
           "WELL_BELOW", "RARE", "ROLES", "NEEDS_FRICTION", "has_friction"]

ABOUT = 0.30
NEAR_FACTOR = 1.5
HARM = 1.10
EXCESS_MIN = 0.10
RECOVER = 0.5
WELL_BELOW = 0.5
RARE = 0.01

#: Role of every finding: calibrated (the drive was fitted to it) or predicted.
ROLES: dict[str, str] = {
    "open_loop_crossover": "calibration", "seek8_conventional_2p5ms": "calibration",
    "random_conventional_12pct": "calibration", "normal_conventional_rare": "calibration",
    "open_loop_no_chattering": "prediction", "sinusoid_500": "prediction", "sinusoid_5000": "prediction",
    "seek8_vsme_1ms": "prediction", "seek8_vsme_faster": "prediction", "symptom_zhat": "prediction",
    "symptom_not_settled": "prediction", "random_vsme_below_1pct": "prediction", "random_separated": "prediction",
    "random_settle_faster": "prediction", "random_settle_faster_fine": "prediction", "every_seek": "prediction",
    "population": "prediction",
}

#: Findings about the special temperature, which multiplies the pivot friction: on a
#: drive simulated without friction the special temperature is the normal one, so they
#: are "not applicable" rather than held or failed by noise alone (issue 8).
NEEDS_FRICTION: frozenset[str] = frozenset({"symptom_zhat", "symptom_not_settled", "random_conventional_12pct"})

#: What the paper prints, with the section or figure each item comes from.
PAPER: dict[str, Any] = {
    "reference": "K. Ohno, R. Horowitz, Microsyst. Technol. 11:621-631 (2005)",
    "design": {"L_mr": [0.35386, 3356.4], "K": 600.45, "G": [27920.0, 3.4652],
               "closed_loop_eigenvalues": [0.959, 0.658, 0.584, [0.259, 0.319], [0.259, -0.319]],
               "source": "Sec. 3.1, Eqs. 38-39 and the Eq. 36 eigenvalues"},
    "sinusoid": {"gain_perturbation": 0.30,
                 "500": "with the conventional estimator the estimation error cannot be ignored; the VSME's is "
                        "suppressed to the nominal level",
                 "5000": "no big difference between the VSME and the conventional estimator",
                 "source": "Sec. 3.1, Figs. 5-7 (no numbers printed)"},
    "open_loop": {"crossover_hz": 1000.0, "chattering": "no noticeable chattering",
                  "source": "Sec. 3.1, Fig. 4 ('around 1 kHz')"},
    "seek_8track": {"gain_perturbation": -0.30, "vsme_settle_s": 1.0e-3, "conventional_settle_s": 2.5e-3,
                    "source": "Sec. 3.1, Figs. 8-9 ('1 ms', 'almost 2.5 ms')"},
    "symptom": {"most_sensitive": "zhat", "special_not_settled_s": 5.0e-3,
                "source": "Sec. 3.2, Fig. 10 ('not settled for more than 5 ms'; zhat the most sensitive)"},
    "random_seek": {"n_min": 1000, "conventional_off_track_probability": 0.12, "vsme_off_track_probability_max": 0.01,
                    "window_tracks": 0.025, "source": "Sec. 3.2, Figs. 11-12, Abstract and Conclusion"},
}


@dataclass(frozen=True)
class Finding:
    """One finding of the paper as checked on this run.

    Attributes
    ----------
    key : str
        Short identifier.
    figure : str
        Where the paper states it.
    claim : str
        The paper's finding.
    criterion : str
        How it is judged here.
    measured : str
        This run's numbers.
    holds : bool or None
        None when it could not be evaluated (missing data) or does not apply.
    role : {"calibration", "prediction"}
        Whether the drive was calibrated to it (:data:`ROLES`).
    applicable : bool
        False when the simulated drive lacks what the finding is about (a finding of
        :data:`NEEDS_FRICTION` on a drive without pivot friction); ``holds`` is then None.
    """

    key: str
    figure: str
    claim: str
    criterion: str
    measured: str
    holds: bool | None
    role: str = ""
    applicable: bool = True

    def __post_init__(self) -> None:
        object.__setattr__(self, "role", ROLES[self.key])

    def as_dict(self) -> dict[str, Any]:
        """The finding as a JSON-ready dict."""
        return asdict(self)


def _ms(v: float | None) -> str:
    return "never" if v is None else f"{v * 1e3:.2f} ms"


def _sinusoid(r: dict[str, Any]) -> list[Finding]:
    a, b = r["500"], r["5000"]
    nom, conv, vs = a["nominal_rms_est_error"], a["conventional_rms_est_error"], a["vsme_rms_est_error"]
    excess = conv - nom
    departs = excess >= EXCESS_MIN * nom
    recovers = (conv - vs) >= RECOVER * excess if excess > 0 else False
    f1 = Finding("sinusoid_500", "Figs. 5-6", PAPER["sinusoid"]["500"],
                 f"conventional RMS estimation error >= {1 + EXCESS_MIN:.2f} x nominal, and the VSME recovers at least "
                 f"{RECOVER:.0%} of the conventional excess over nominal",
                 f"RMS estimation error: nominal {nom:.4f}, conventional {conv:.4f} "
                 f"({conv / nom:.2f} x nominal), VSME {vs:.4f} track; VSME recovers "
                 f"{(conv - vs) / excess if excess > 0 else float('nan'):.0%} of the excess (component at 500 Hz: "
                 f"{a['nominal_est_error_at_f']:.4f}, {a['conventional_est_error_at_f']:.4f}, "
                 f"{a['vsme_est_error_at_f']:.4f})",
                 bool(departs and recovers))
    pc, pv = b["conventional_rms_position_error"], b["vsme_rms_position_error"]
    ec, ev = b["conventional_rms_est_error"], b["vsme_rms_est_error"]
    sweep = _noise_text(r)
    sub = b.get("vsme_spectrum")
    f2 = Finding("sinusoid_5000", "Fig. 7", PAPER["sinusoid"]["5000"],
                 f"VSME RMS position and estimation errors each <= {HARM:.2f} x the conventional ones (at the "
                 "configured PES noise)",
                 f"RMS position error: conventional {pc:.4f}, VSME {pv:.4f} track ({pv / pc:.2f} x); "
                 f"RMS estimation error: conventional {ec:.4f}, VSME {ev:.4f} track ({ev / ec:.2f} x)"
                 + (f"; the VSME's position error peaks at {sub['peak_hz']:.0f} Hz ({sub['at_half_f_tracks']:.4f} "
                    f"track at half the reference frequency, {sub['at_f_tracks']:.4f} at it; conventional "
                    f"{b['conventional_spectrum']['at_half_f_tracks']:.4f} and "
                    f"{b['conventional_spectrum']['at_f_tracks']:.4f})" if sub else "")
                 + sweep["5000"],
                 bool(pv <= HARM * pc and ev <= HARM * ec))
    f1 = replace(f1, measured=f1.measured + sweep["500"])
    return [f1, f2]


def _noise_text(r: dict[str, Any]) -> dict[str, str]:
    """The 500 Hz recovery and the 5 kHz ratio noise-free and over the PES noise sweep."""
    out = {"500": "", "5000": ""}
    parts5, parts0 = [], []
    nf = r.get("noise_free")
    if nf:
        a, b = nf["500"], nf["5000"]
        ex = a["conventional_rms_est_error"] - a["nominal_rms_est_error"]
        if ex > 0:
            parts0.append(f"noise-free {(a['conventional_rms_est_error'] - a['vsme_rms_est_error']) / ex:.0%}")
        parts5.append(f"noise-free {b['vsme_rms_position_error'] / b['conventional_rms_position_error']:.2f} x")
    for p in r.get("noise_sweep") or []:
        if p.get("recovery_500") is not None:
            parts0.append(f"PES noise x{p['scale']:g} {p['recovery_500']:.0%}")
        parts5.append(f"PES noise x{p['scale']:g} {p['position_ratio_5000']:.2f} x")
    if parts0:
        out["500"] = "; the recovery " + ", ".join(parts0)
    if parts5:
        out["5000"] = "; the position-error ratio " + ", ".join(parts5)
    return out


def _open_loop(r: dict[str, Any]) -> list[Finding]:
    fc = r.get("crossover_hz")
    p = PAPER["open_loop"]["crossover_hz"]
    f1 = Finding("open_loop_crossover", "Fig. 4", "open-loop crossover around 1 kHz",
                 f"Welch-estimated crossover within [{p / NEAR_FACTOR:.0f}, {p * NEAR_FACTOR:.0f}] Hz",
                 "no crossover found in the coherent band" if fc is None else
                 f"crossover {fc:.0f} Hz (phase margin {r['phase_margin_deg']:.1f} deg, gain margin "
                 f"{r['gain_margin_db'] if r['gain_margin_db'] is not None else float('nan'):.1f} dB); "
                 f"analytic drive loop {r['analytic_drive_loop']['crossover_hz']:.0f} Hz",
                 None if fc is None else bool(p / NEAR_FACTOR <= fc <= p * NEAR_FACTOR))
    c = r["vs_drive_loop_crossover_band"]
    ok = c["bins"] > 0 and c["rms_mag_db"] <= 1.0 and c["rms_phase_deg"] <= 5.0
    f2 = Finding("open_loop_no_chattering", "Fig. 4", "no noticeable chattering from the variable-structure term",
                 "in 0.5-2 kHz, over bins with coherence above the threshold, the Welch estimate with the Eq. 41 "
                 "term differs from the analytic linear drive loop by at most 1 dB and 5 deg RMS",
                 "no coherent bins in 0.5-2 kHz" if c["bins"] == 0 else
                 f"{c['bins']} bins in {c['band_hz'][0]:.0f}-{c['band_hz'][1]:.0f} Hz: RMS differences "
                 f"{c['rms_mag_db']:.2f} dB, {c['rms_phase_deg']:.1f} deg (mean {c['mean_mag_db']:+.2f} dB, "
                 f"largest {c['max_mag_db']:.2f} dB, {c['max_phase_deg']:.1f} deg); coherence at crossover "
                 f"{r['coherence_at_crossover'] if r['coherence_at_crossover'] is not None else float('nan'):.3f}",
                 bool(ok) if c["bins"] > 0 else None)
    return [f1, f2]


def _seek8(r: dict[str, Any]) -> list[Finding]:
    P = PAPER["seek_8track"]
    cv = list(r["conventional_settle_s"])
    vs = list(r["vsme_settle_s"])
    mv, mc = r["vsme_settle_median_s"], r["conventional_settle_median_s"]
    out = []
    for key, med, tgt, who in (("seek8_vsme_1ms", mv, P["vsme_settle_s"], "vsme"),
                               ("seek8_conventional_2p5ms", mc, P["conventional_settle_s"], "conventional")):
        vals = [x for x in r[f"{who}_settle_s"] if x is not None]
        rng = f"{_ms(min(vals))} - {_ms(r[f'{who}_settle_max_s'])}" if vals else "none settled"
        name = "VSME" if who == "vsme" else "conventional"
        out.append(Finding(key, "Fig. 8", f"{name} settles in about {tgt * 1e3:g} ms",
                           f"median settle time of the 10 seeks within +-{ABOUT:.0%} of {tgt * 1e3:g} ms",
                           f"median {_ms(med)} (range {rng})",
                           None if med is None else bool(abs(med - tgt) <= ABOUT * tgt)))
    worst_v = None if any(v is None for v in vs) else max(vs)
    best_c = None if all(v is None for v in cv) else min(v for v in cv if v is not None)
    faster = worst_v is not None and (best_c is None or worst_v < best_c)
    out.append(
        Finding(
            "seek8_vsme_faster",
            "Fig. 8",
            "the VSME settles clearly faster than the conventional controller",
            "every VSME seek settles before every conventional seek",
            f"slowest VSME {_ms(worst_v)}, fastest conventional {_ms(best_c)}",
            bool(faster),
        )
    )
    return out


def _symptom(r: dict[str, Any]) -> list[Finding]:
    s = r["sensitivity"]
    most = max(s, key=lambda k: s[k])
    f1 = Finding(
        "symptom_zhat",
        "Fig. 10",
        "the integral state zhat is the variable most sensitive to the special temperature",
        "relative change (special vs normal) of mean |zhat| exceeds that of the RMS position and estimation errors "
        "over the settling span",
        f"relative change: zhat {s['zhat']:.2f}, position {s['position']:.2f}, estimation error "
        f"{s['estimation_error']:.2f}",
        most == "zhat",
    )
    st_s = r["special"]["settle_after_reference_s"]
    st_n = r["normal"]["settle_after_reference_s"]
    lim = PAPER["symptom"]["special_not_settled_s"]
    holds = (st_s is None or st_s > lim) and (st_n is not None and (st_s is None or st_n < st_s))
    pr = r.get("printed")
    f2 = Finding(
        "symptom_not_settled",
        "Fig. 10",
        "at the special temperature the head is not settled for more than 5 ms",
        "with the integral reading in use: settle time after the reference end > 5 ms (or never) at the special "
        "temperature, shorter at normal",
        f"reading in use: normal {_ms(st_n)}, special {_ms(st_s)}"
        + (f"; with the integral updated in seek mode (as printed): normal "
           f"{_ms(pr['normal']['settle_after_reference_s'])}, special {_ms(pr['special']['settle_after_reference_s'])}"
           if pr else ""),
        bool(holds),
    )
    return [f1, f2]


def _random(r: dict[str, Any]) -> list[Finding]:
    P = PAPER["random_seek"]
    c, v = r["conventional"], r["vsme"]
    pv = v["off_track_probability"]

    def ci(s: dict[str, Any]) -> str:
        return f"{s['off_track_probability']:.3f} [{s['ci95'][0]:.3f}, {s['ci95'][1]:.3f}]"

    t12 = P["conventional_off_track_probability"]
    law = r.get("law", {})
    how = f"gamma = {law.get('gamma', float('nan')):g}, delta = {law.get('delta_tracks', float('nan')):g} track"
    out = [Finding("random_conventional_12pct", "Sec. 3.2", "conventional off-track probability 12 %",
                   f"the evaluation-set 95 % interval overlaps {t12:.2f} +- 0.03 (calibrated on its own set)",
                   f"conventional {ci(c)} (n = {c['n']}), special_scale = {r['special_scale']:.4g}",
                   bool(c["ci95"][0] <= t12 + 0.03 and c["ci95"][1] >= t12 - 0.03)),
           Finding("random_vsme_below_1pct", "Sec. 3.2", "VSME off-track probability below 1 %",
                   "evaluation-set probability < 0.01 (fresh seeks; gamma and the integral gating were chosen on "
                   "the tuning set)",
                   f"VSME {ci(v)} (n = {v['n']}; {how})", bool(pv < P["vsme_off_track_probability_max"])),
           Finding("random_separated", "Figs. 11-12", "VSME's off-track probability well below the conventional one",
                   f"VSME's upper 95 % bound below {WELL_BELOW:g} x the conventional lower bound (at most half, "
                   "intervals separated)",
                   f"conventional {ci(c)}, VSME {ci(v)}; intervals "
                   f"{'separated' if r['intervals_separated'] else 'overlap'}",
                   bool(v["ci95"][1] < WELL_BELOW * c["ci95"][0]))]
    sc, sv = c["settle_after_reference_s_median"], v["settle_after_reference_s_median"]
    # lower by more than one control update, the settle times' resolution (a smaller difference of
    # the medians is not one a drive could show); an older result without it: any difference
    res_s = float(r.get("update_s", 0.0))
    out.append(
        Finding(
            "random_settle_faster",
            "Figs. 11-12",
            "settling time reduced with the VSME",
            "in the IEEJ benchmark's +-0.1 track settle window: median settle time after the reference end lower "
            "with the VSME by more than one control update (never settled counts as infinite)",
            f"median after the reference (+-0.1 track): conventional {_ms(sc)}, VSME {_ms(sv)}; never settled: "
            f"conventional {c['never_settled_fraction']:.1%}, VSME {v['never_settled_fraction']:.1%}",
            bool(sv is not None and (sc is None or sv < sc - res_s)),
        )
    )
    fc, fv = c.get("fine_settle_after_reference_s_median"), v.get("fine_settle_after_reference_s_median")
    w = P["window_tracks"]
    out.append(
        Finding(
            "random_settle_faster_fine",
            "Figs. 11-12",
            "settling time reduced with the VSME (in the paper's own window)",
            f"in the paper's +-{w * 100:g} % window of a pitch (the hold of its seek-failure test): median time after "
            "the reference end at which the hold began lower with the VSME by more than one control update (a seek "
            "whose hold never began counts as infinite; more than half such: no median)",
            f"median after the reference (+-{w:g} track): conventional {_ms(fc)}, VSME {_ms(fv)}",
            None if not c.get("fine_settle_available", False)
            else bool(fv is not None and (fc is None or fv < fc - res_s)),
        )
    )
    return out


def _population(r: dict[str, Any]) -> list[Finding]:
    w = r["worst"]
    pop = r["population"]
    fails = [c for c in r["cells"] if not c["passes"]]
    return [Finding(
        "population", "Secs. 3.1-3.2 (VCM gain -30 % and +30 %, the special temperature)",
        "the VSME is robust: it holds across the drives' VCM gain perturbation and the pivot nonlinearity",
        f"on every cell of the design population (VCM gain {', '.join(f'{g:g}' for g in pop['gain_factors'])} x "
        f"{' and '.join(pop['temperatures'])} temperature x the uniform and the log-uniform distance populations, "
        f"{r['seeks_per_cell']} fresh seeks a cell): {r['criterion']}",
        f"worst cell {w['label']}: VSME {w['vsme']['failures']} of {w['seeks']}, conventional "
        f"{w['conventional']['failures']}, p = {w['p_vsme_worse']:.3g}; "
        + (f"{len(fails)} of {len(r['cells'])} cells fail: " + ", ".join(c["label"] for c in fails[:6])
           if fails else f"all {len(r['cells'])} cells pass"),
        bool(r["all_pass"]))]


def _normal(r: dict[str, Any]) -> list[Finding]:
    c = r["conditions"]["normal"]["conventional"]
    p = c["off_track_probability"]
    return [Finding("normal_conventional_rare", "Fig. 10, Sec. 3.2",
                    "at normal temperature the conventional controller rarely fails (failures come with the special "
                    "temperature)", f"conventional off-track probability at normal temperature <= {RARE:.0%}",
                    f"conventional {p:.3f} [{c['ci95'][0]:.3f}, {c['ci95'][1]:.3f}] (n = {c['n']})", bool(p <= RARE))]


def _every_seek(r: dict[str, Any]) -> list[Finding]:
    worst = []
    for temp in ("normal", "special"):
        for row in r[temp]["decades"]:
            worst.append((row["p_vsme_worse"], temp, row))
    p, temp, row = min(worst, key=lambda t: t[0])
    counts = "; ".join(
        f"{t}: "
        + ", ".join(
            f"{x['lo']:g}-{x['hi']:g} {x['vsme']['failures']}/{x['conventional']['failures']}" for x in r[t]["decades"]
        )
        for t in ("normal", "special")
    )
    return [Finding("every_seek", "Sec. 3.2 (all seek lengths)",
                    "the VSME compensates the pivot nonlinearity: it fails no more often than the conventional "
                    "controller at any seek length",
                    "in every distance decade of a log-uniform population, at both temperatures, the VSME is not "
                    "significantly worse than the conventional controller on the same seeks (one-sided exact McNemar, "
                    "p >= 0.05)",
                    f"VSME/conventional failures per decade (tracks) - {counts}; smallest p = {p:.3g} ({temp}, "
                    f"{row['lo']:g}-{row['hi']:g} tracks)", bool(p >= 0.05))]


def has_friction(drive: dict[str, Any]) -> bool:
    """Whether a drive snapshot (``results["drive"]``) simulates pivot friction."""
    return bool(drive.get("friction", True)) and float(drive.get("friction_breakaway_a", 1.0)) > 0.0


def evaluate_findings(results: dict[str, Any]) -> list[Finding]:
    """All findings, in the order of the paper's figures; those of
    :data:`NEEDS_FRICTION` are not applicable when ``results["drive"]`` has no friction."""
    out: list[Finding] = []
    for key, fn in (("open_loop", _open_loop), ("sinusoid", _sinusoid), ("seek_8track", _seek8),
                    ("symptom", _symptom), ("random_seek", _random), ("random_seek", _normal),
                    ("every_seek", _every_seek), ("robustness", _population)):
        if key in results:
            out += fn(results[key])
    if not has_friction(results.get("drive", {})):
        why = ("not applicable: the simulated drive has no pivot friction ([drive] friction = false or "
               "friction_breakaway_a = 0), so the special temperature is the normal one. ")
        out = [replace(f, holds=None, applicable=False, measured=why + f.measured) if f.key in NEEDS_FRICTION else f
               for f in out]
    return out
