"""Figures of the reproduction report (matplotlib, ``Agg`` backend, PNG files).

One function per paper figure; each takes the traces an experiment returned and a
path, draws, saves and closes. Units: tracks, ms, mA, Hz.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ._style import _COL, _LAB, _plt, _save
from .analysis_figures import fig_ablation, fig_every_seek, fig_sensitivity, fig_sinusoid_reach
from .follow_figures import (
    fig_follow_budget,
    fig_follow_gamma,
    fig_follow_population,
    fig_follow_sensitivity,
    fig_follow_spectrum,
)
from .loop_figures import loop_phase_deg
from .robustness_figures import fig_release_curve, fig_robustness
from .text import friction_label

__all__ = ["FigureSpec", "make_figures"]

class FigureSpec(dict):
    """``{"file", "caption", "section"}`` of one written figure."""


def fig_open_loop(tr: dict[str, Any], path: Path) -> None:
    """Fig. 4: Bode plot of the Welch estimate against the analytic loops, and the coherence."""
    plt = _plt()
    f = tr["f_hz"][1:]
    fig, ax = plt.subplots(3, 1, figsize=(8, 8.5), sharex=True, gridspec_kw={"height_ratios": [3, 3, 1.6]})
    cmin = tr["coherence_min"]
    ref = loop_phase_deg(tr["L_drive"][1:])  # the analytic loop on its branch; the estimates beside it
    for key, lab, kw in (("L_design", "design loop (rigid body, no delay)", dict(color="0.6", lw=1.2, ls="--")),
                         ("L_drive", "analytic drive loop (modes, delay)", dict(color="k", lw=1.2)),
                         ("L_lin", "Welch, VSME linear part (v = 0)", dict(color="tab:green", lw=0.8, alpha=0.7)),
                         ("L_est", "Welch, VSME with Eq. 41 term", dict(color="tab:blue", lw=1.0))):
        H = tr[key][1:]
        mag = 20 * np.log10(np.abs(H))
        ph = loop_phase_deg(H) if key == "L_design" else ref + np.degrees(np.angle(H / tr["L_drive"][1:]))
        if key.startswith("L_est") or key == "L_lin":
            mask = (tr["coherence" if key == "L_est" else "coherence_lin"][1:] > cmin)
            ax[0].semilogx(f, np.where(mask, mag, np.nan), label=lab, **kw)
            ax[0].semilogx(f, np.where(mask, np.nan, mag), color=kw["color"], lw=0.5, alpha=0.3)
            ax[1].semilogx(f, np.where(mask, ph, np.nan), **kw)
        else:
            ax[0].semilogx(f, mag, label=lab, **kw)
            ax[1].semilogx(f, ph, **kw)
    ax[0].axhline(0, color="0.3", lw=0.6)
    if tr.get("crossover_hz"):
        for a in ax[:2]:
            a.axvline(tr["crossover_hz"], color="tab:blue", lw=0.6, ls=":")
    ax[0].set_ylabel("|L| (dB)")
    ax[0].set_ylim(-40, 60)
    ax[0].legend(fontsize=8, loc="lower center", bbox_to_anchor=(0.5, 1.02), ncol=2, frameon=False)
    ax[1].set_ylabel("phase (deg, unwrapped)")
    from matplotlib.ticker import MultipleLocator

    ax[1].yaxis.set_major_locator(MultipleLocator(90))
    ax[1].axhline(-180, color="0.3", lw=0.6)
    ax[2].semilogx(f, tr["coherence"][1:], color="tab:blue", lw=1.0, label="Eq. 41 term")
    ax[2].semilogx(f, tr["coherence_lin"][1:], color="tab:green", lw=0.8, label="linear part")
    ax[2].axhline(cmin, color="0.3", lw=0.6, ls="--")
    ax[2].set_ylim(0, 1.05)
    ax[2].set_ylabel("coherence")
    ax[2].set_xlabel("frequency (Hz)")
    ax[2].legend(fontsize=8, loc="lower right")
    for a in ax:
        a.grid(True, which="both", lw=0.3)
    fig.suptitle("Fig. 4: open-loop frequency response (faint: coherence below %.2f)" % cmin, fontsize=10)
    _save(fig, path)


def fig_sinusoid(traces: dict[str, Any], freq: str, signal: str, path: Path, title: str) -> None:
    """Figs. 5-7: position (with reference) or estimation error over the last periods."""
    plt = _plt()
    f = float(freq)
    span = 4.0 / f
    fig, ax = plt.subplots(2 if signal == "position" else 1, 1, figsize=(8, 6 if signal == "position" else 3.6),
                           squeeze=False, sharex=True)
    for name in ("nominal", "conventional", "vsme"):
        tr = traces[freq][name]
        t = tr["t_s"]
        m = t >= t[-1] - span
        tm = (t[m] - t[m][0]) * 1e3
        if signal == "position":
            ax[0, 0].plot(tm, tr["position_tracks"][m], color=_COL[name], lw=1.0, label=_LAB[name])
            ax[1, 0].plot(tm, tr["position_error_tracks"][m], color=_COL[name], lw=1.0)
        else:
            ax[0, 0].plot(tm, tr["estimation_error_tracks"][m], color=_COL[name], lw=1.0, label=_LAB[name])
    if signal == "position":
        tr = traces[freq]["nominal"]
        m = tr["t_s"] >= tr["t_s"][-1] - span
        ax[0, 0].plot((tr["t_s"][m] - tr["t_s"][m][0]) * 1e3, tr["reference_tracks"][m], color="k", lw=0.8, ls="--",
                      label="reference")
        ax[0, 0].set_ylabel("position (tracks)")
        ax[1, 0].set_ylabel("position error (tracks)")
    else:
        ax[0, 0].set_ylabel("estimation error (tracks)")
    ax[-1, 0].set_xlabel("time (ms), last four periods")
    ax[0, 0].legend(fontsize=8, loc="lower center", bbox_to_anchor=(0.5, 1.02), ncol=2, frameon=False)
    fig.suptitle(title, fontsize=10)
    for a in ax.ravel():
        a.grid(True, lw=0.3)
    _save(fig, path)


def fig_seek8(traces: dict[str, Any], signal: str, path: Path, window: float) -> None:
    """Figs. 8-9: the ten 8-track seeks of each controller overlaid."""
    plt = _plt()
    fig, ax = plt.subplots(1, 2, figsize=(9, 4), sharey=True)
    for a, name in zip(ax, ("conventional", "vsme"), strict=True):
        for tr in traces[name]:
            sgn = np.sign(tr["distance_tracks"])
            t = tr["t_s"] * 1e3
            col = "tab:blue" if sgn > 0 else "tab:orange"
            if signal == "position":
                a.plot(t, sgn * tr["position_tracks"], color=col, lw=0.8)
            else:
                a.plot(t, tr["estimation_error_tracks"], color=col, lw=0.8)
        if signal == "position":
            d = abs(traces[name][0]["distance_tracks"])
            a.axhspan(d - window, d + window, color="0.85", zorder=0)
            a.set_ylim(d - 1.5, d + 1.5)
            a.set_ylabel("|position| (tracks)")
        else:
            a.set_ylabel("estimation error (tracks)")
        a.set_title(
            ("conventional" if name == "conventional" else "VSME (Eq. 41)") + ": forward (blue), backward (orange)",
            fontsize=9,
        )
        a.set_xlabel("time from seek start (ms)")
        a.grid(True, lw=0.3)
    ax[1].set_ylabel("")
    fig.suptitle("Fig. %s: 8-track seeks, VCM gain -30 %%" % ("8" if signal == "position" else "9"), fontsize=10)
    _save(fig, path)


def fig_symptom(traces: dict[str, Any], path: Path) -> None:
    """Fig. 10: position error, estimation error and zhat from the start of settling."""
    plt = _plt()
    fig, ax = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    for cond, kw in (("normal", dict(color="0.3", lw=0.8)), ("special", dict(color="k", lw=1.8))):
        tr = traces[cond]
        m = tr["t_s"] >= -0.5e-3
        t = tr["t_s"][m] * 1e3
        lab = f"{cond} temperature ({friction_label(tr['scale'], tr.get('friction', True))})"
        ax[0].plot(t, tr["position_error_tracks"][m], label=lab, **kw)
        ax[1].plot(t, tr["estimation_error_tracks"][m], **kw)
        ax[2].plot(t, tr["zhat_a"][m] * 1e3, **kw)
    ax[0].set_ylim(-1, 1)
    ax[0].set_ylabel("position error y (tracks)")
    ax[1].set_ylabel("estimation error e (tracks)")
    ax[2].set_ylabel("zhat (mA)")
    ax[2].set_xlabel("time from the end of the seek reference (ms)")
    ax[0].legend(fontsize=8, loc="lower center", bbox_to_anchor=(0.5, 1.02), ncol=2, frameon=False)
    fig.suptitle("Fig. 10: full-stroke seek, VSME linear part (no discontinuous term)", fontsize=10)
    for a in ax:
        a.grid(True, lw=0.3)
    _save(fig, path)


def fig_strip(strip: dict[str, Any], title: str, path: Path, hold_s: float) -> None:
    """Figs. 11-12: fine position (+-1 track), coarse position and seek-complete flag."""
    plt = _plt()
    fig, ax = plt.subplots(3, 1, figsize=(9, 6.5), sharex=True, gridspec_kw={"height_ratios": [2, 2, 1]})
    t0 = 0.0
    start = 0.0
    for i, tr in enumerate(strip["trajectories"]):
        d = float(strip["distance_tracks"][i])
        t = tr["t_s"]
        fine = np.clip(tr["position_tracks"] - d, -1.0, 1.0)
        flag = np.zeros_like(t)
        st = float(strip["settle_time_s"][i])
        if np.isfinite(st):
            flag[t >= st + hold_s] = 1.0
        tt = (t0 + t) * 1e3
        col = "tab:red" if strip["off_track"][i] else "tab:green"
        ax[0].plot(tt, fine, color="k", lw=0.6)
        ax[0].axvspan(tt[0], tt[-1], color=col, alpha=0.06, lw=0)
        ax[1].plot(tt, (start + tr["position_tracks"]) / 1e3, color="k", lw=0.8)
        ax[2].step(tt, flag, color="k", lw=0.8, where="post")
        t0 += t[-1] + (t[1] - t[0])
        start += d
    ax[0].set_ylabel("fine position\nerror (tracks)")
    ax[0].set_ylim(-1.05, 1.05)
    ax[1].set_ylabel("coarse position\n(k tracks from\nthe first start)")
    ax[2].set_ylabel("seek\ncomplete")
    ax[2].set_ylim(-0.2, 1.2)
    ax[2].set_xlabel("time (ms); shading: green = seek passed, red = off-track")
    ax[0].set_title(title, fontsize=10)
    for a in ax:
        a.grid(True, lw=0.3)
    _save(fig, path)


def fig_settle_hist(traces: dict[str, Any], path: Path) -> None:
    """Distribution of settle times after the reference end (never settled shown at the right)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 3.8))
    allv = np.concatenate([traces["settle_after_reference_s"][k] for k in ("conventional", "vsme")])
    fin = allv[np.isfinite(allv)]
    hi = float(np.max(fin)) * 1e3 if fin.size else 5.0
    lo = min(0.0, float(np.min(fin)) * 1e3) if fin.size else 0.0
    bins = np.linspace(lo, hi * 1.02 + 1e-6, 40)
    for k in ("conventional", "vsme"):
        v = traces["settle_after_reference_s"][k] * 1e3
        never = np.mean(~np.isfinite(v))
        ax.hist(v[np.isfinite(v)], bins=bins, alpha=0.55, color=_COL[k],
                label=f"{'VSME (Eq. 42)' if k == 'vsme' else 'conventional'}; never settled {never:.1%}")
    ax.set_xlabel("settle time after the end of the reference (ms)")
    ax.set_ylabel("seeks")
    ax.legend(fontsize=8)
    ax.set_title("Random seeks at the special temperature: settle-time distribution", fontsize=10)
    ax.grid(True, lw=0.3)
    _save(fig, path)


def fig_window_curve(traces: dict[str, Any], path: Path, paper_window: float) -> None:
    """Failure probability against the half-width of the off-track window."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 4))
    w = np.array(traces["windows_tracks"])
    sty = {"special": "-", "normal": "--", "no_friction": ":"}
    for key, curve in traces["curves"].items():
        cond, est = key.split("/")
        ax.plot(w * 100, curve, ls=sty[cond], marker="o", ms=3, color=_COL[est],
                label=f"{'VSME' if est == 'vsme' else 'conventional'}, {cond.replace('_', ' ')}")
    ax.axvline(paper_window * 100, color="k", lw=0.8)
    ax.text(paper_window * 100, 0.5, " paper: +-2.5 %", fontsize=8, va="center")
    ax.set_xscale("log")
    ticks = [x * 100 for x in w]
    ax.set_xticks(ticks)
    ax.set_xticklabels([f"{t:g}" for t in ticks])
    ax.minorticks_off()
    ax.set_xlabel("off-track window half-width (% of a track pitch)")
    ax.set_ylabel("off-track probability")
    ax.set_ylim(0.0, 1.0)  # a probability: the axis shows nothing outside [0, 1]
    for ln in ax.lines:
        ln.set_clip_on(False)  # markers at 0 and 1 drawn whole on the frame
    ax.legend(fontsize=7, ncol=2, loc="lower center", bbox_to_anchor=(0.5, 1.02), frameon=False)
    ax.grid(True, which="both", lw=0.3)
    _save(fig, path)


def make_figures(traces: dict[str, Any], results: dict[str, Any], out: Path) -> list[FigureSpec]:
    """Write every figure into ``out``; return their file names, captions and sections."""
    out = Path(out)
    specs: list[FigureSpec] = []

    def add(name: str, section: str, caption: str) -> Path:
        specs.append(FigureSpec(file=name, caption=caption, section=section))
        return out / name

    if "open_loop" in traces:
        fig_open_loop(
            traces["open_loop"],
            add(
                "fig04_open_loop.png",
                "open_loop",
                "Fig. 4: loop transfer estimated by Welch's method against the analytic loops, and the coherence.",
            ),
        )
    if "sinusoid" in traces:
        s = traces["sinusoid"]
        fig_sinusoid(s, "500", "position", add("fig05_sinusoid_500_position.png", "sinusoid",
                     "Fig. 5: 500 Hz reference, position and position error."), "Fig. 5: 500 Hz, VCM gain +30 %")
        fig_sinusoid(s, "500", "estimation", add("fig06_sinusoid_500_estimation.png", "sinusoid",
                     "Fig. 6: 500 Hz reference, estimation error."), "Fig. 6: 500 Hz, estimation error")
        fig_sinusoid(s, "5000", "position", add("fig07_sinusoid_5000_position.png", "sinusoid",
                     "Fig. 7: 5 kHz reference, position and position error."), "Fig. 7: 5 kHz, VCM gain +30 %")
        fig_sinusoid(s, "5000", "estimation", add("fig07b_sinusoid_5000_estimation.png", "sinusoid",
                     "Fig. 7 (b): 5 kHz reference, estimation error."), "5 kHz, estimation error")
    if "seek_8track" in traces:
        w = results["seek_8track"]["settle_window_tracks"]
        fig_seek8(traces["seek_8track"], "position", add("fig08_seek8_position.png", "seek_8track",
                  "Fig. 8: 8-track seeks, position near the target (grey: settle window)."), w)
        fig_seek8(traces["seek_8track"], "estimation", add("fig09_seek8_estimation.png", "seek_8track",
                  "Fig. 9: 8-track seeks, estimation error."), w)
    if "symptom" in traces:
        fig_symptom(traces["symptom"], add("fig10_symptom.png", "symptom",
                    "Fig. 10: full-stroke seek at normal (thin) and special (bold) temperature."))
    if "random_seek" in traces:
        rs = traces["random_seek"]
        hold = results["seek_settings"]["settle_hold_s"]
        fig_strip(
            rs["strip"]["conventional"],
            "Fig. 11: random seeks without the VSME (conventional)",
            add("fig11_random_conventional.png", "random_seek", "Fig. 11: random seeks, conventional controller."),
            hold,
        )
        fig_strip(rs["strip"]["vsme"], "Fig. 12: random seeks with the VSME (Eq. 42)",
                  add("fig12_random_vsme.png", "random_seek", "Fig. 12: random seeks, VSME (Eq. 42)."), hold)
        fig_settle_hist(rs, add("random_settle_hist.png", "random_seek",
                        "Settle times after the end of the reference, evaluation set, special temperature."))
        fig_window_curve(rs, add("random_offtrack_window.png", "random_seek",
                         "Fixed-interval failure probability against the window half-width, all three friction "
                         "conditions."),
                         results["random_seek"]["criterion"]["window_tracks"])
    if "every_seek" in results:
        fig_every_seek(results["every_seek"], add("every_seek_decades.png", "every_seek",
                       "Off-track probability by distance decade on log-uniform seeks, both temperatures."))
    if "ablation" in results:
        fig_ablation(results["ablation"], add("ablation.png", "ablation",
                     "Ablation of the VSME on the paper's random seeks (same seek ids for every variant)."))
    if "sensitivity" in results:
        fig_sensitivity(results["sensitivity"], add("sensitivity_map.png", "sensitivity",
                        "Off-track probability over friction scale x VCM gain; stars: the calibrated drive."))
    if "robustness" in results:
        fig_robustness(results["robustness"], add("robustness_matrix.png", "robustness",
                       "The drive population: off-track probability (colour) and failures / seeks per VCM gain factor "
                       "x distance decade, both controllers, both temperatures, both distance populations."))
    if "release_curve" in results:
        fig_release_curve(results["release_curve"], add("release_curve.png", "release_curve",
                          "VSME failures against the integral's release delay over the population's cells; shaded: "
                          "the delays at which every cell passes."))
    if "track_following" in results:
        tf = results["track_following"]
        fig_follow_population(tf, add("follow_population.png", "track_following",
                              "Track following: 3-sigma head position error against the VCM gain factor, every "
                              "controller on the same records (95 % intervals), both temperatures."))
        fig_follow_spectrum(tf, add("follow_spectrum.png", "track_following",
                            "Track following: PES amplitude spectra at the nominal gain, and each against the "
                            "integral observer's."))
        fig_follow_sensitivity(tf, add("follow_sensitivity.png", "track_following",
                               "Track following: the sensitivity measured from the records on the seek engine "
                               "against the linear loop's."))
        fig_follow_budget(tf, add("follow_budget.png", "track_following",
                          "Track following: the budget, each source alone (bars: simulated on the seek engine; "
                          "ticks: analytic on the linear loop)."))
        fig_follow_gamma(tf, add("follow_gamma.png", "track_following",
                         "Track following: the cost of Eq. 42's discontinuous term against gamma (paired 95 % "
                         "intervals), Eq. 41's for scale."))
    if "sinusoid_analysis" in results:
        fig_sinusoid_reach(results["sinusoid_analysis"], add("sinusoid_reach.png", "sinusoid_analysis",
                           "The linear model of Figs. 5-7 over the innovation gain and the low-pass cut-off."))
    return specs
