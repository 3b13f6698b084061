"""``vsme follow --plot``: the PES amplitude spectrum, the sensitivity and the budget."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .._paths import atomic_write

__all__ = ["plot_follow"]


def plot_follow(fs: Any, out: dict[str, Any], path: str) -> None:
    """Three panels, one curve (or bar pair) per case of ``out`` (the ``--json`` result
    with ``pes_spectrum``): the measured PES amplitude spectral density (Welch) over the
    analytic one (dashed), ``|S|`` of each case's lifted loop, and each source's 3-sigma,
    simulated (solid) against analytic (hatched). Written atomically to ``path`` (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..design.budget import pes_spectrum

    cases = [c for c in out["cases"] if c.get("pes_spectrum")]
    fig, ax = plt.subplots(3, 1, figsize=(8, 10))
    for c in cases:
        case = fs.cases[c["case"] - 1]
        loop = fs.loop(case)
        f = np.asarray(c["pes_spectrum"]["f_hz"])
        line, = ax[0].loglog(f[1:], c["pes_spectrum"]["asd_pct_per_rthz"][1:], lw=0.8, label=f"{c['case']} {c['name']}")
        psd = pes_spectrum(loop, fs.disturbances, f[1:])
        total = np.sum([v for v in psd.values()], axis=0) if psd else np.zeros(f.size - 1)
        ax[0].loglog(f[1:], np.sqrt(total) * 100.0 / fs.track_rad, "--", color=line.get_color(), lw=0.8)
        ax[1].semilogx(f[1:], 20 * np.log10(np.abs(loop.sensitivity(f[1:]))), color=line.get_color(), lw=0.8)
    ax[0].set_ylabel("PES ASD (% track / sqrt Hz)")
    ax[0].set_title("PES spectrum: Welch of the records (solid), analytic without runout lines (dashed)")
    ax[0].legend(loc="best", fontsize=7)
    ax[1].set_ylabel("|S| (dB)")
    ax[1].set_xlabel("frequency (Hz)")
    names = [k for k in (cases[0]["budget"] if cases else {}) if k != "total"]
    width = 0.8 / max(len(cases), 1)
    for i, c in enumerate(cases):
        x = np.arange(len(names)) + i * width
        sim = [c["budget"][n]["simulated_pct"] or 0.0 for n in names]
        ana = [c["budget"][n]["analytic_pct"] or 0.0 for n in names]
        ax[2].bar(x, sim, width * 0.5, label=f"{c['case']} simulated")
        ax[2].bar(x + width * 0.5, ana, width * 0.5, hatch="//", fill=False, label=f"{c['case']} analytic")
    ax[2].set_xticks(np.arange(len(names)) + 0.4 - width / 2)
    ax[2].set_xticklabels(names, fontsize=8)
    ax[2].set_ylabel("3-sigma (% track), source alone")
    if not names:  # run with --no-budget: say so rather than draw empty axes
        ax[2].set_axis_off()
        ax[2].text(0.5, 0.5, "no budget (run without --no-budget for each source's 3-sigma)",
                   transform=ax[2].transAxes, ha="center", va="center", fontsize=9)
    elif cases:
        ax[2].legend(loc="best", fontsize=6, ncol=2)
    for a in ax:
        a.grid(True, alpha=0.3)
    fig.tight_layout()
    try:
        atomic_write(Path(path), lambda fh: fig.savefig(fh, format="png", dpi=100), "--plot")
    finally:
        plt.close(fig)
