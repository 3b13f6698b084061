"""Figures of campaign summaries and comparisons (matplotlib, ``Agg``, PNG files).

Plain data in (lists of bin rows and count tables, the shapes of ``summary.json``
and ``compare.json``), one PNG out per function. Probabilities are drawn in percent,
distances in tracks, times in ms; 95 % Clopper-Pearson intervals as bands or bars.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .figures import _plt, _save

__all__ = ["fig_rate_curve", "fig_settle_cdf", "fig_rate_conditions", "fig_failures", "fig_compare_bins", "format_p"]


def format_p(p: float) -> str:
    """A p-value in 3 significant digits; ``"<1e-300"`` below that (float64 underflows
    near 1e-308 to 0, which is not a probability of zero)."""
    return "<1e-300" if p < 1e-300 else f"{p:.3g}"

def _log_ticks(ax: Any, axis: str = "x") -> None:
    """1-2-5 tick labels in plain numbers on a log axis, no minor labels."""
    from matplotlib.ticker import LogLocator, NullFormatter, ScalarFormatter

    a = ax.xaxis if axis == "x" else ax.yaxis
    lo, hi = ax.get_xlim() if axis == "x" else ax.get_ylim()
    wide = lo > 0 and hi / lo > 1e3
    a.set_major_locator(LogLocator(base=10.0, subs=(1.0,) if wide else (1.0, 2.0, 5.0)))
    fmt = ScalarFormatter()
    fmt.set_scientific(False)
    a.set_major_formatter(fmt)
    a.set_minor_formatter(NullFormatter())


_COLORS = ("tab:blue", "tab:red", "tab:green", "tab:purple", "tab:orange", "tab:brown", "tab:olive", "tab:cyan")


def _rate_band(ax: Any, rows: Sequence[dict[str, Any]], color: str, label: str) -> None:
    """Probability per bin as a step curve over the bins, its interval as a band; bins
    without seeks are gaps. A single-valued bin (``lo == hi``) is a point with an error bar."""
    if len(rows) == 1 and rows[0]["lo"] == rows[0]["hi"]:
        r = rows[0]
        if r["seeks"]:
            p = 100 * r["probability"]
            ax.errorbar([r["lo"]], [p], yerr=[[p - 100 * r["ci95"][0]], [100 * r["ci95"][1] - p]], fmt="o",
                        color=color, capsize=3, label=label)
        return
    edges = np.array([r["lo"] for r in rows] + [rows[-1]["hi"]], dtype=float)
    has = np.array([bool(r["seeks"]) for r in rows])
    p = np.array([100 * r["probability"] if r["seeks"] else np.nan for r in rows])
    lo = np.array([100 * r["ci95"][0] if r["seeks"] else np.nan for r in rows])
    hi = np.array([100 * r["ci95"][1] if r["seeks"] else np.nan for r in rows])
    ax.stairs(p, edges, color=color, lw=1.8, label=label, baseline=None)
    ax.fill_between(edges, np.r_[lo, lo[-1]], np.r_[hi, hi[-1]], step="post", where=np.r_[has, has[-1]],
                    color=color, alpha=0.2, lw=0)


def fig_rate_curve(curves: Sequence[dict[str, Any]], path: Path, *, xlabel: str, title: str, log_x: bool = True,
                   window_note: str = "") -> None:
    """Off-track probability against a continuous bin variable (e.g. ``|distance|``).

    Parameters
    ----------
    curves : sequence of dict
        ``{"label": str, "rows": [{"lo", "hi", "failures", "seeks", "probability",
        "ci95"}, ...]}`` per curve; bins without seeks are not drawn.
    path : Path
        PNG file written.
    xlabel, title : str
    log_x : bool
        Logarithmic x axis (distances).
    window_note : str
        Appended to the y label (e.g. the off-track window).
    """
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 4.2))
    for i, c in enumerate(curves):
        _rate_band(ax, c["rows"], _COLORS[i % len(_COLORS)], c["label"])
    if log_x:
        ax.set_xscale("log")
    top = ax.get_ylim()[1]
    ax.set_ylim(0.0, min(100.0, top))  # a probability: nothing below 0 %; a curve at 0 % is drawn on the frame
    for art in ax.lines + ax.collections:
        art.set_clip_on(False)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("off-track probability (%)" + window_note)
    ax.grid(True, which="both", lw=0.3)
    ax.legend(fontsize=8, loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=2, frameon=False)
    fig.suptitle(title, fontsize=10)
    _save(fig, path)


def fig_settle_cdf(series: Sequence[dict[str, Any]], path: Path, *, title: str) -> None:
    """Empirical CDFs of settle time on a log time axis, quantiles marked.

    Parameters
    ----------
    series : sequence of dict
        ``{"label", "values" (s, sorted, inf = never settled), "counts", "bold" (bool),
        "quantiles": {"p50": s or None, ...}}``. The CDF is the share of *all* seeks
        of the series, so it ends below 1 by the share that never settled (stated in
        the legend); quantiles are marked on bold series.
    path : Path
    title : str
    """
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 4.4))
    for i, s in enumerate(series):
        v = np.asarray(s["values"], dtype=float)
        c = np.asarray(s["counts"], dtype=float)
        n = c.sum()
        if n == 0:
            continue
        cdf = np.cumsum(c) / n
        fin = np.isfinite(v) & (v > 0)
        never = int(c[~np.isfinite(v)].sum())
        color = "k" if s.get("bold") else _COLORS[i % len(_COLORS)]
        lab = f"{s['label']} (n = {int(n)}" + (f", {never} not settled)" if never else ")")
        lw = 2.0 if s.get("bold") else 1.1
        if fin.any():
            ax.step(1e3 * v[fin], cdf[fin], where="post", color=color, lw=lw, label=lab)
        else:  # no seek of the series settled: its legend entry still says so
            ax.plot([], [], color=color, lw=lw, label=lab)
        if s.get("bold"):
            offsets = ((8, -12), (-8, -14), (-8, 6))
            for j, (name, q) in enumerate(s.get("quantiles", {}).items()):
                if q is None or not np.isfinite(q) or q <= 0:
                    continue
                level = float(name[1:]) / 100.0
                ax.plot([1e3 * q], [level], "o", color=color, ms=5)
                dx, dy = offsets[min(j, len(offsets) - 1)]
                ax.annotate(f"{name} {1e3 * q:.2f} ms", (1e3 * q, level), textcoords="offset points", xytext=(dx, dy),
                            fontsize=8, color=color, ha="left" if dx > 0 else "right")
    ax.set_xscale("log")
    _log_ticks(ax)
    ax.set_ylim(0, 1.02)
    ax.set_xlabel("settle time from the seek start (ms, log scale)")
    ax.set_ylabel("share of seeks settled")
    ax.set_title(title, fontsize=10)
    ax.grid(True, which="both", lw=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7, loc="upper left")
    _save(fig, path)


def fig_rate_conditions(panels: Sequence[dict[str, Any]], path: Path, *, title: str) -> None:
    """Off-track probability by discrete conditions (gain bins, temperatures), one panel each.

    Parameters
    ----------
    panels : sequence of dict
        ``{"xlabel": str, "labels": [str, ...], "rows": [bin row, ...]}``.
    path : Path
    title : str
    """
    plt = _plt()
    fig, axs = plt.subplots(1, len(panels), figsize=(min(9.0, 4.0 * len(panels) + 1), 3.8), squeeze=False)
    for ax, pnl in zip(axs[0], panels, strict=True):
        rows = pnl["rows"]
        x = np.arange(len(rows))
        for xi, r in zip(x, rows, strict=True):
            if not r["seeks"]:
                continue
            p = 100 * r["probability"]
            ax.errorbar([xi], [p], yerr=[[p - 100 * r["ci95"][0]], [100 * r["ci95"][1] - p]], fmt="o",
                        color="tab:blue", capsize=4)
            ax.annotate(f"{r['failures']}/{r['seeks']}", (xi, 100 * r["ci95"][1]), textcoords="offset points",
                        xytext=(0, 4), ha="center", fontsize=7)
        ax.set_xticks(x)
        ax.set_xticklabels(pnl["labels"], fontsize=8, rotation=20 if len(rows) > 3 else 0)
        ax.set_xlim(-0.6, len(rows) - 0.4)
        ax.set_ylim(0.0, min(100.0, ax.get_ylim()[1] * 1.1))
        ax.set_xlabel(pnl["xlabel"])
        ax.set_ylabel("off-track probability (%)")
        ax.grid(True, axis="y", lw=0.3)
    fig.suptitle(title, fontsize=10)
    _save(fig, path)


def fig_failures(sample: dict[str, np.ndarray], hists: dict[str, dict[str, Any]], path: Path, *,
                 window_tracks: float, title: str) -> None:
    """Where the failing seeks end: peak error in the off-track test and final error.

    Parameters
    ----------
    sample : dict of ndarray
        ``distance`` (absolute seek distance, tracks), ``peak`` and ``final``
        (absolute error, tracks) of the failing seeks drawn in the scatter (the caller
        states which).
    hists : dict
        ``{"peak": h, "final": h}`` with ``h = {"edges", "counts", "below", "above",
        "non_finite"}`` over every failing seek (log-spaced edges, tracks).
    path : Path
    window_tracks : float
        Off-track window (tracks), drawn as a line.
    title : str
    """
    plt = _plt()
    fig, ax = plt.subplots(1, 2, figsize=(9, 5.0))
    d = np.asarray(sample["distance"], dtype=float)
    for key, color, lab in (("peak", "tab:red", "peak |error| in the off-track test"),
                            ("final", "tab:blue", "|final error| (end of the record)")):
        y = np.asarray(sample[key], dtype=float)
        ok = np.isfinite(y) & (y > 0) & (d > 0)
        ax[0].scatter(d[ok], y[ok], s=6, alpha=0.5, color=color, lw=0,
                      label=lab + (f" ({int((~ok).sum())} zero or non-finite not drawn)" if (~ok).any() else ""))
        h = hists[key]
        e = np.asarray(h["edges"], dtype=float)
        ax[1].stairs(np.asarray(h["counts"], dtype=float), e, color=color, lw=1.5,
                     label=f"{lab}; below {e[0]:g}: {h['below']}, above {e[-1]:g}: {h['above']}, "
                           f"non-finite: {h['non_finite']}")
    ax[0].axhline(window_tracks, color="0.3", lw=0.8, ls="--")
    ax[1].axvline(window_tracks, color="0.3", lw=0.8, ls="--")
    for a in ax:
        a.grid(True, which="both", lw=0.3)
    ax[0].set_xscale("log")
    ax[0].set_yscale("log")
    _log_ticks(ax[0], "x")
    _log_ticks(ax[0], "y")
    used = [int(i) for key in ("peak", "final") for i in np.flatnonzero(np.asarray(hists[key]["counts"]) > 0)]
    if used:
        e = np.asarray(hists["peak"]["edges"], dtype=float)
        ax[1].set_xlim(float(e[max(0, min(used) - 5)]), float(e[min(e.size - 1, max(used) + 6)]))
    ax[0].set_xlabel("|seek distance| (tracks)")
    ax[0].set_ylabel("|position error| (tracks)")
    ax[1].set_xscale("log")
    ax[1].set_xlabel("|position error| (tracks)")
    ax[1].set_ylabel("failing seeks per bin")
    handles = ax[0].get_legend_handles_labels()[0][:2] + ax[1].get_legend_handles_labels()[0][:2]
    texts = ax[0].get_legend_handles_labels()[1][:2] + ax[1].get_legend_handles_labels()[1][:2]
    fig.legend(handles, [t if i < 2 else "histogram: " + t for i, t in enumerate(texts)], fontsize=7,
               loc="lower center", ncol=1, frameon=False)
    fig.suptitle(title + " (dashed: the off-track window)", fontsize=10)
    _save(fig, path, rect=(0, 0.2, 1, 1))


def fig_compare_bins(bins: Sequence[dict[str, Any]], labels: Sequence[str], path: Path, *, names: tuple[str, str],
                     xlabel: str, title: str) -> None:
    """Both controllers per bin: off-track probability with intervals, and the paired
    settle-time difference (Hodges-Lehmann, with its interval; an open marker where
    the bin is too small for one); each bin's verdict written above it.

    Parameters
    ----------
    bins : sequence of dict
        Bin objects of ``compare.json`` (``a_failures``, ``a_seeks``, ``a_ci95``, ``b_...``,
        ``verdict``, ``settle``).
    labels : sequence of str
        Tick label of each bin.
    path : Path
    names : (str, str)
        Legend names of A and B.
    xlabel, title : str
    """
    plt = _plt()
    fig, ax = plt.subplots(2, 1, figsize=(9, 6.8), sharex=True, gridspec_kw={"height_ratios": [3, 2]})
    x = np.arange(len(bins))
    top = 0.0
    for side, dx, color, name in (("a", -0.12, "tab:blue", names[0]), ("b", 0.12, "tab:red", names[1])):
        first = True
        for xi, b in zip(x, bins, strict=True):
            n = b[f"{side}_seeks"]
            if not n:
                continue
            p = 100 * b[f"{side}_failures"] / n
            lo, hi = (100 * v for v in b[f"{side}_ci95"])
            top = max(top, hi)
            ax[0].errorbar([xi + dx], [p], yerr=[[p - lo], [hi - p]], fmt="o", color=color, capsize=4,
                           label=name if first else None)
            first = False
    for xi, b in zip(x, bins, strict=True):
        v = {"a_better": f"{names[0]} better", "b_better": f"{names[1]} better",
             "no_practical_difference": "below the\npractical threshold"}.get(b["verdict"], "no difference")
        ax[0].annotate(f"{v}\np (Holm) {format_p(b['p_holm'])}", (xi, top * 1.04 + 1e-9), ha="center", va="bottom",
                       fontsize=7, fontweight="bold" if b["verdict"] in ("a_better", "b_better") else "normal")
        s = b["settle"]
        if s["difference_s"] is not None:
            m = 1e3 * s["difference_s"]
            if s["ci95_s"] is None:  # too few seeks for an interval at that confidence
                ax[1].plot([xi], [m], "s", color="k", mfc="none")
            else:
                lo, hi = (1e3 * t for t in s["ci95_s"])
                ax[1].errorbar([xi], [m], yerr=[[m - lo], [hi - m]], fmt="s", color="k", capsize=4)
    ax[0].set_ylim(0, top * 1.3 + 1e-6)
    ax[0].set_ylabel("off-track probability (%)")
    ax[0].legend(fontsize=8, loc="lower left", bbox_to_anchor=(0.0, 1.0), ncol=2, frameon=False)
    ax[0].grid(True, axis="y", lw=0.3)
    ax[1].axhline(0.0, color="0.3", lw=0.8)
    ax[1].set_ylabel(f"settle time {names[1]} - {names[0]}\n(ms, Hodges-Lehmann, 95 %)", fontsize=8)
    ax[1].grid(True, axis="y", lw=0.3)
    ax[1].set_xticks(x)
    ax[1].set_xticklabels(labels, fontsize=8)
    ax[1].set_xlim(-0.6, len(bins) - 0.4)
    ax[1].set_xlabel(xlabel)
    fig.suptitle(title, fontsize=10)
    _save(fig, path)
