"""``report.md`` and ``report.html`` of ``vsme reproduce``, from the content of ``results.json``.

Everything the report says is computed from the results dictionary (numbers,
verdicts, roles, calibration statements), so the report cannot disagree with
``results.json``. The experiment sections are in :mod:`vsme.report.sections`, the
analyses beyond the paper in :mod:`vsme.report.analyses`.
"""

from __future__ import annotations

import functools
from pathlib import Path
from typing import IO, Any

from .._paths import atomic_write
from .analyses import analysis_sections, notes
from .document import Document
from .follow_sections import follow_sections
from .robustness_sections import robustness_sections
from .sections import experiment_sections
from .text import eig, fnum, ms, prob, verdict

__all__ = ["build_document", "write_reports", "verdict"]


def _findings(doc: Document, res: dict[str, Any]) -> None:
    fs = res["findings"]
    pred = [f for f in fs if f["role"] == "prediction"]
    cal = [f for f in fs if f["role"] == "calibration"]
    n_pred = sum(1 for f in pred if f["holds"])
    n_cal = sum(1 for f in cal if f["holds"])
    na = [f for f in fs if not f.get("applicable", True)]
    pred_n = sum(1 for f in pred if f.get("applicable", True))
    cal_n = sum(1 for f in cal if f.get("applicable", True))
    doc.h(1, "Findings")
    doc.p(
        f"**{n_pred} of {pred_n} predictions hold** on the simulated drive; {n_cal} of {cal_n} calibration "
        "targets are met"
        + (
            f" ({len(na)} findings about the special temperature do not apply: the drive is simulated without "
            "pivot friction)"
            if na
            else ""
        )
        + ". A *calibration* finding is one the drive was fitted to (what the paper reports of the "
        "conventional controller and of the drive); a *prediction* is everything about the VSME, measured on seek ids "
        "that the calibration and the tuning never saw. Each finding is judged by the criterion in the fourth "
        "column, fixed in `vsme.experiments.findings` before the run."
    )
    doc.table(["role", "paper (figure)", "finding", "criterion here", "this run", "verdict"],
              [[f["role"], f["figure"], f["claim"], f["criterion"], f["measured"],
                verdict(f["holds"], f.get("applicable", True))]
               for f in pred + cal], verdict_col=5)


def _paper_table(doc: Document, res: dict[str, Any]) -> None:
    P = res["paper"]
    ol, sn, s8, rs, dz = res["open_loop"], res["sinusoid"], res["seek_8track"], res["random_seek"], res["design"]
    a, b = sn["500"], sn["5000"]
    doc.h(1, "The paper's numbers and this run's")
    rows = [
        ["Estimator gain K (Eq. 38)", f"{P['design']['K']:g}", f"{dz['K']:.2f}", P["design"]["source"]],
        [
            "L_mr (Eq. 38)",
            ", ".join(f"{v:g}" for v in P["design"]["L_mr"]),
            ", ".join(f"{v:.5g}" for v in dz["L_mr"]),
            P["design"]["source"],
        ],
        [
            "Hyperplane G (Eq. 39)",
            ", ".join(f"{v:g}" for v in P["design"]["G"]),
            ", ".join(f"{v:.5g}" for v in dz["G"])
            + (" (Eq. 28 design; see design notes)" if dz["G_from_riccati"] else ""),
            P["design"]["source"],
        ],
        [
            "Closed-loop eigenvalues (Eq. 36)",
            eig(P["design"]["closed_loop_eigenvalues"]),
            eig(dz["closed_loop_eigenvalues"]),
            P["design"]["source"],
        ],
        [
            "Open-loop crossover (Hz)",
            "around 1000",
            f"{fnum(ol['crossover_hz'], '.0f')} (Welch); "
            f"{fnum(ol['analytic_drive_loop']['crossover_hz'], '.0f')} (analytic drive loop)",
            P["open_loop"]["source"],
        ],
        [
            "500 Hz RMS estimation error (track)",
            "VSME at the nominal level, conventional larger",
            f"nominal {a['nominal_rms_est_error']:.4f}, conventional {a['conventional_rms_est_error']:.4f}, "
            f"VSME {a['vsme_rms_est_error']:.4f}",
            P["sinusoid"]["source"],
        ],
        [
            "5 kHz RMS position error (track)",
            "no big difference",
            f"conventional {b['conventional_rms_position_error']:.4f}, VSME {b['vsme_rms_position_error']:.4f}",
            P["sinusoid"]["source"],
        ],
        ["8-track settle, VSME", "1 ms", f"median {ms(s8['vsme_settle_median_s'])}", P["seek_8track"]["source"]],
        [
            "8-track settle, conventional",
            "almost 2.5 ms",
            f"median {ms(s8['conventional_settle_median_s'])}",
            P["seek_8track"]["source"],
        ],
        ["Off-track probability, conventional", "12 %", prob(rs["conventional"]), P["random_seek"]["source"]],
        ["Off-track probability, VSME", "less than 1 %", prob(rs["vsme"]), P["random_seek"]["source"]],
    ]
    doc.table(["quantity", "paper", "this run", "source in the paper"], rows)
    doc.p("Probabilities with exact (Clopper-Pearson) 95 % intervals; errors in tracks.")


def _calibration(doc: Document, res: dict[str, Any]) -> None:
    cal, tun, used = res["calibration"], res["tuning"], res["used"]
    doc.h(1, "Calibration of the drive (conventional controller only)")
    rec = cal if cal["mode"] == "recalibrated" else (cal.get("record") or {})
    doc.p("The paper does not give the drive parameters its results rest on. They are fitted only to what the paper "
          "reports of the conventional controller and of the drive (Fig. 8's conventional seek, 12 % at the special "
          "temperature, a crossover around 1 kHz, rare failures at normal temperature, stability at +-30 % gain), by "
          "differential evolution on fixed seek ids (`vsme.experiments.calibration`); the VSME is never run. "
          + ("This run recalibrated (`--recalibrate`)." if cal["mode"] == "recalibrated" else
             "This run used the configured drive; the last full calibration is recorded in "
             "`vsme.experiments.calibration.CALIBRATION_RECORD`" + (" and the configured drive is the one it found."
                                                                    if cal.get("drive_matches_record") else
                                                                    ", but the configured drive differs from it.")))
    if rec.get("parameters"):
        vals = rec.get("values", {})
        doc.table(["parameter", "range", "calibrated", "where the range comes from"],
                  [[p["name"], f"{p['lo']:g} - {p['hi']:g} {p['unit']}", fnum(vals.get(p["name"]), ".4g"), p["source"]]
                   for p in rec["parameters"]])
        if rec.get("statement"):
            doc.p(rec["statement"], note=not rec.get("feasible", True))
        opt = rec.get("optimiser", {})
        doc.p(
            f"Optimiser: {opt.get('name', '?')} (popsize {opt.get('popsize')}, {opt.get('maxiter')} generations, seed "
            f"{opt.get('seed')}, Sobol start with the configured drive as a member) and a Nelder-Mead refinement "
            f"({opt.get('polish_evaluations', 0)} evaluations); {rec.get('evaluations', '?')} evaluations of "
            f"{opt.get('seeks', '?')} calibration seeks per temperature; loss {fnum(rec.get('loss'), '.3g')}."
        )
    chk = cal["check"]
    m = chk["measures"]
    doc.table(
        ["target (conventional)", "paper", "this drive", "met"],
        [
            [
                "8-track settle, gain -30 %",
                "almost 2.5 ms",
                ms(m["seek8_conventional_settle_s"]),
                "yes" if chk["met"]["seek8_conventional_settle_s"] else "no",
            ],
            [
                "off-track, special temperature",
                "12 %",
                f"{m['special_off_track']:.3f}",
                "yes" if chk["met"]["special_off_track"] else "no",
            ],
            [
                "off-track, normal temperature",
                "rare (<= 1 %)",
                f"{m['normal_off_track']:.3f}",
                "yes" if chk["met"]["normal_off_track"] else "no",
            ],
            [
                "crossover (drive loop)",
                "around 1 kHz",
                f"{fnum(m['crossover_hz'], '.0f')} Hz",
                "yes" if chk["met"]["crossover_hz"] else "no",
            ],
            [
                "stable at gain 0.7, 1, 1.3",
                "-",
                ", ".join("yes" if v["stable"] else "no" for v in m["loops"].values()),
                "yes" if chk["met"]["stability"] else "no",
            ],
        ],
    )
    doc.p(f"Calibration set: {m['seeks']} seeks of the paper's population per temperature (ids from "
          f"{res['sets']['calibration']['first_id']}); special_scale = {used['special_scale']:.4g}.")
    doc.h(2, "The VSME's own settings (tuning set)")
    if tun["mode"] == "recalibrated":
        rd, gm = tun["readings"], tun["gamma"]
        items = [tun["delta_statement"] + ".", rd["statement"], gm["statement"]]
    else:
        r = tun.get("record") or {}
        items = [tun["delta_statement"] + (" (the configured delta follows it)." if tun["delta_follows_rule"]
                                           else " (the configured delta differs from it)."),
                 (r.get("readings", {}).get("statement", "no recorded tuning") + " " + r.get("gamma", {}).get(
                     "statement", "")).strip(),
                 "The configured settings " + ("are those of the recorded tuning." if tun.get("matches_record")
                                               else "differ from the recorded tuning.")]
        rd = r.get("readings")
    doc.ul(items)
    doc.p(
        "Integral reading in use: "
        + ", ".join(
            f"`{k} = {used[k]}`"
            for k in ("integrate_in_seek", "integral_release_s", "integral_gate_tracks", "initial_value_compensation")
        )
        + "; the rule that chose it, fixed before the evaluation: "
        + (rd or {}).get("rule", "(see vsme.experiments.readings)")
    )
    if rd and rd.get("rows"):
        doc.table(
            [
                "reading",
                "what it does",
                "keeps the printed design",
                "VSME <= conventional in every decade",
                "worst decade excess",
                "VSME failures (both temperatures)",
                "conventional failures",
            ],
            [
                [
                    r["name"],
                    r["text"],
                    "yes" if r["admissible"] else "no",
                    "yes" if r["passes"] else "no",
                    str(r["worst_excess"]),
                    str(r["vsme_failures"]),
                    str(r["conventional_failures"]),
                ]
                for r in rd["rows"]
            ],
        )


def _populations(doc: Document, res: dict[str, Any]) -> None:
    doc.h(1, "Seek populations")
    rows = []
    for p in res["populations"]:
        n = p.get("set", {}).get("n", p.get("seeks"))
        rows.append([p["name"], str(n), f"{p['distance']} on [{p['distance_min']:g}, {p['distance_max']:g}] tracks"
                     + (" (whole tracks)" if p.get("whole_tracks") else ""),
                     p.get("direction", "random"), f"{p.get('gain_factor')}", f"{p.get('friction_level')}",
                     str(p.get("temperature"))])
    doc.table(["population", "seeks", "distance distribution", "direction", "VCM gain factor", "friction level",
               "temperature"], rows)
    doc.p("The paper's random seeks are uniform over the stroke, so 99 % of them are longer than 1000 tracks; the "
          "log-uniform population gives every decade of seek length the same weight.")


def build_document(res: dict[str, Any]) -> Document:
    """The report as a :class:`Document`."""
    m = res["meta"]
    doc = Document("Ohno & Horowitz (2005), Section 3, on the simulated drive")
    doc.p(
        f"`vsme reproduce`{' --quick' if m['quick'] else ''}{' --recalibrate' if m['recalibrated'] else ''}, "
        f"vsme {m['vsme_version']}, {m['created']}, configuration {m['config_source']}, seed {m['seed']}, "
        f"{m['elapsed_s']:.0f} s. Paper: {res['paper']['reference']}. Errors in tracks, times in seconds unless "
        "marked; "
        "numbers are in `results.json` beside this report."
    )
    if m["quick"]:
        doc.p(
            "Quick run: fewer seeks and shorter records than the full run; intervals are wider accordingly.", note=True
        )
    _findings(doc, res)
    robustness_sections(doc, res)
    follow_sections(doc, res)
    _paper_table(doc, res)
    _calibration(doc, res)
    _populations(doc, res)
    experiment_sections(doc, res)
    analysis_sections(doc, res)
    notes(doc, res)
    doc.h(1, "Reproduce")
    doc.p(
        "`vsme reproduce [CONFIG] [--quick] [--out DIR] [--recalibrate] [--quiet]`. The `[reproduce]` section of a "
        "configuration file (`vsme config` prints the preset) sets seeds, sizes and the experiment choices quoted "
        "above."
    )
    return doc


def write_reports(res: dict[str, Any], out: Path) -> tuple[Path, Path]:
    """Write ``report.md`` and ``report.html`` into ``out``, each atomically
    (:func:`vsme._paths.atomic_write`: a full disk leaves no half-written report)."""
    doc = build_document(res)
    out = Path(out)
    md, ht = out / "report.md", out / "report.html"
    for path, text in ((md, doc.markdown()), (ht, doc.html())):
        atomic_write(path, functools.partial(_write_bytes, text.encode("utf-8")), "--out")
    return md, ht


def _write_bytes(data: bytes, fh: IO[bytes]) -> None:
    fh.write(data)
