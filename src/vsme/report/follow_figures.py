"""Figures of the track-following section: 3-sigma across the drive population, the
PES spectra, the budget by source and the cost of Eq. 42's gamma.

Each function takes the plain ``track_following`` entry of ``results.json`` and a path;
no upward imports.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ._style import MAX_WIDTH_IN, _plt, _save

__all__ = ["fig_follow_population", "fig_follow_spectrum", "fig_follow_sensitivity", "fig_follow_budget",
           "fig_follow_gamma", "CONTROLLER_LABELS"]

#: Legend text of each controller.
CONTROLLER_LABELS = {"conventional": "conventional (K = 0)", "integral": "integral observer (no VS term)",
                     "eq41": "VSME, Eq. 41", "eq42": "VSME, Eq. 42"}
_STYLE = {"conventional": ("tab:gray", "o", "-"), "integral": ("tab:blue", "s", "-"),
          "eq41": ("tab:red", "^", "--"), "eq42": ("tab:green", "v", ":")}


def fig_follow_population(tf: dict[str, Any], path: Path) -> None:
    """3-sigma (head, % track) against the VCM gain factor, one panel per temperature,
    one line per controller with its 95 % interval as error bars."""
    plt = _plt()
    temps = tf["temperatures"]
    fig, axes = plt.subplots(1, len(temps), figsize=(MAX_WIDTH_IN, 3.4), sharey=True, squeeze=False)
    n = len(tf["controllers"])
    for ax, temp in zip(axes[0], temps, strict=True):
        for k, label in enumerate(tf["controllers"]):
            cells = sorted((c for c in tf["cells"] if c["controller"] == label and c["temperature"] == temp),
                           key=lambda c: c["gain_factor"])
            g = np.array([c["gain_factor"] for c in cells]) * (1.0 + 0.006 * (k - (n - 1) / 2))  # apart
            y = np.array([np.nan if c["three_sigma_pct"] is None else c["three_sigma_pct"] for c in cells])
            lo = np.array([np.nan if not c["interval_pct"] else c["interval_pct"][0] for c in cells])
            hi = np.array([np.nan if not c["interval_pct"] else c["interval_pct"][1] for c in cells])
            col, mk, ls = _STYLE.get(label, ("k", "o", "-"))
            ax.errorbar(g, y, yerr=[y - lo, hi - y], color=col, marker=mk, ls=ls, ms=4, lw=1.1, capsize=2,
                        label=CONTROLLER_LABELS.get(label, label))
        ax.set_title(f"{temp} temperature", fontsize=9)
        ax.set_xlabel("VCM gain factor")
        ax.grid(True, alpha=0.3)
    axes[0][0].set_ylabel("3-sigma head position error (% track)")
    axes[0][0].legend(fontsize=7, loc="upper center")
    _save(fig, path)


def fig_follow_spectrum(tf: dict[str, Any], path: Path) -> None:
    """PES amplitude spectra (Welch over the records) of every controller at the nominal
    gain, with the ratio of each to the integral observer's."""
    plt = _plt()
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(MAX_WIDTH_IN, 5.2), sharex=True,
                                  gridspec_kw={"height_ratios": [2.0, 1.0]})
    base = tf["spectrum"].get("integral")
    for label in tf["controllers"]:
        sp = tf["spectrum"].get(label)
        if not sp:
            continue
        col, _, ls = _STYLE.get(label, ("k", "o", "-"))
        f = np.asarray(sp["f_hz"])
        a = np.asarray(sp["asd_pct_per_rthz"])
        ax.loglog(f[1:], a[1:], color=col, ls=ls, lw=0.9, label=CONTROLLER_LABELS.get(label, label))
        if base and label != "integral":
            ax2.semilogx(f[1:], 20 * np.log10(a[1:] / np.asarray(base["asd_pct_per_rthz"])[1:]), color=col, ls=ls,
                         lw=0.9)
    ax.set_ylabel("PES ASD (% track / sqrt Hz)")
    ax.set_title(f"PES spectra at VCM gain {tf['nominal_gain']:g}, {tf['temperatures'][0]} temperature", fontsize=9)
    ax.legend(fontsize=7)
    ax.grid(True, which="both", alpha=0.3)
    ax2.axhline(0.0, color="tab:blue", lw=0.8)
    ax2.set_ylabel("dB vs integral")
    ax2.set_xlabel("frequency (Hz)")
    ax2.grid(True, which="both", alpha=0.3)
    _save(fig, path)


def fig_follow_sensitivity(tf: dict[str, Any], path: Path) -> None:
    """The sensitivity measured from the records on the seek engine (markers, where the
    PES is coherent with its measurement-side input) against the linear loop's ``|S|``
    (lines), every controller at the nominal gain."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(MAX_WIDTH_IN, 4.0))
    for label in tf["controllers"]:
        sp = tf["spectrum"].get(label) or {}
        if "sensitivity_f_hz" not in sp:
            continue
        col, mk, ls = _STYLE.get(label, ("k", "o", "-"))
        f = np.asarray(sp["sensitivity_f_hz"])
        name = CONTROLLER_LABELS.get(label, label)
        ax.semilogx(f, sp["sensitivity_measured_db"], color=col, marker=mk, ms=2.5, ls="none", alpha=0.6,
                    label=f"{name}: measured")
        if "sensitivity_analytic_db" in sp:
            ax.semilogx(f, sp["sensitivity_analytic_db"], color=col, ls=ls, lw=1.0, label=f"{name}: linear loop")
    ax.axhline(0.0, color="k", lw=0.6)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("|S| (dB)")
    ax.set_title(f"Sensitivity at VCM gain {tf['nominal_gain']:g}: measured from the records (coherence >= 0.5) "
                 "and the linear loop's", fontsize=9)
    ax.legend(fontsize=7, ncol=2, loc="lower right")
    ax.grid(True, which="both", alpha=0.3)
    _save(fig, path)


def fig_follow_budget(tf: dict[str, Any], path: Path) -> None:
    """The budget: each source's 3-sigma alone (simulated on the seek engine, solid;
    analytic on the linear loop, hatched), the controllers side by side."""
    plt = _plt()
    labels = [c for c in tf["controllers"] if tf["budget"].get(c)]
    names = [k for k in tf["budget"][labels[0]] if k != "total"] if labels else []
    fig, ax = plt.subplots(figsize=(MAX_WIDTH_IN, 3.6))
    width = 0.8 / max(len(labels), 1)
    x = np.arange(len(names))
    for k, label in enumerate(labels):
        b = tf["budget"][label]
        col, _, _ = _STYLE.get(label, ("k", "o", "-"))
        sim = [b[n]["simulated_pct"] or 0.0 for n in names]
        ana = [np.nan if b[n]["analytic_pct"] is None else b[n]["analytic_pct"] for n in names]
        xs = x - 0.4 + width * (k + 0.5)
        ax.bar(xs, sim, width * 0.9, color=col, alpha=0.75, label=CONTROLLER_LABELS.get(label, label))
        ax.scatter(xs, ana, marker="_", s=120, color="k", zorder=3, label="analytic (linear loop)" if k == 0 else None)
    ax.set_xticks(x)
    ax.set_xticklabels([n.replace("_", " ") for n in names], fontsize=8)
    ax.set_xlabel("source")
    ax.set_ylabel("3-sigma of the source alone (% track)")
    ax.set_title(f"Budget at VCM gain {tf['nominal_gain']:g}, {tf['temperatures'][0]} temperature "
                 "(quantisers: measured, no analytic model)", fontsize=9)
    ax.legend(fontsize=7)
    ax.grid(True, axis="y", alpha=0.3)
    _save(fig, path)


def fig_follow_gamma(tf: dict[str, Any], path: Path) -> None:
    """The cost (%) of Eq. 42's term against gamma at the nominal gain, each temperature,
    with the paired 95 % interval; Eq. 41's cost as a band for scale."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(MAX_WIDTH_IN, 3.8))
    for temp, col in zip(tf["temperatures"], ("tab:green", "tab:purple", "tab:olive"), strict=False):
        pts = [s for s in tf["gamma_sweep"] if s["temperature"] == temp and s["cost_pct"] is not None]
        g = np.array([s["gamma"] for s in pts])
        c = np.array([s["cost_pct"] for s in pts])
        lo = np.array([s["interval_pct"][0] if s["interval_pct"] else np.nan for s in pts])
        hi = np.array([s["interval_pct"][1] if s["interval_pct"] else np.nan for s in pts])
        xs = np.where(g > 0, g, np.nan)
        ax.semilogx(xs, c, color=col, marker="v", lw=1.1, label=f"Eq. 42, {temp}")
        ax.fill_between(xs, lo, hi, color=col, alpha=0.15)
        e41 = [x for x in tf["costs"] if x["controller"] == "eq41" and x["temperature"] == temp
               and x["gain_factor"] == tf["nominal_gain"]]
        if e41 and e41[0]["cost_pct"] is not None:
            ax.axhline(e41[0]["cost_pct"], color=col, ls="--", lw=0.8,
                       label=f"Eq. 41 (g = {tf['gain_uncertainty']:g}), {temp}")
    ax.axhline(0.0, color="k", lw=0.6)
    ax.set_xlabel("gamma of Eq. 42")
    ax.set_ylabel("3-sigma vs integral observer (%)")
    ax.set_title(f"Cost of the discontinuous term in track following, VCM gain {tf['nominal_gain']:g}", fontsize=9)
    ax.legend(fontsize=7)
    ax.grid(True, which="both", alpha=0.3)
    _save(fig, path)
