"""Campaign summary: off-track probability with exact intervals, settle-time quantiles, figures.

The summary streams over the chunk files a batch at a time (only the columns it
needs, :func:`~vsme.campaign.reader.iter_batches`), so its memory does not grow with
the number of seeks: off-track counts per bin, status counts, settle times counted
by value (:class:`~vsme.stats.ValueCounter`: exact quantiles, because the engine
reports settle times on the control-update grid), histograms of the failing seeks'
errors, and the first :data:`FAILURE_SAMPLE` failing seeks for a scatter plot.

Bins: ``|distance|`` by decade (log-spaced; :data:`CURVE_BINS_PER_DECADE` per decade
for the figure), VCM gain factor in equal-width bins over the configured range, and
temperature by friction scale. :func:`write_summary` writes ``summary.json``, the
figures (PNG) and ``summary.html`` beside them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .._errors import ConfigError
from ..report import campaign_figures as cf
from ..simulate.population import Population
from ..simulate.status import STATUS_NAMES, count_status
from ..stats import ValueCounter, clopper_pearson
from . import store
from .reader import campaign_from_manifest, iter_batches

__all__ = [
    "controller_label",
    "summarize",
    "collect",
    "write_summary",
    "render_html",
    "binomial",
    "distance_edges",
    "gain_edges",
    "curve_edges",
    "bin_index",
    "describe_distance",
    "settle_quantiles",
    "QUANTILES",
    "FIGURES",
    "FAILURE_SAMPLE",
    "CURVE_BINS_PER_DECADE",
    "ERROR_EDGES_TRACKS",
]

QUANTILES = (("p50", 0.5), ("p99", 0.99), ("p99.9", 0.999))
_GAIN_BINS = 5
#: Bins per decade of the off-track-against-distance figure.
CURVE_BINS_PER_DECADE = 5
#: Failing seeks drawn in the scatter of the failures figure: the first ones by seek id.
FAILURE_SAMPLE = 20000
#: Edges (tracks) of the histograms of the failing seeks' errors: 1e-4 .. 1e4, 10 per decade.
ERROR_EDGES_TRACKS = np.logspace(-4.0, 4.0, 81)
#: Figure files beside ``summary.html`` (each written when it has something to show).
FIGURES = {"distance": "summary_offtrack_distance.png", "settle": "summary_settle_cdf.png",
           "conditions": "summary_offtrack_conditions.png", "failures": "summary_failures.png",
           "cells": "summary_offtrack_matrix.png"}
_COLUMNS = ["distance_tracks", "gain_factor", "temperature_scale", "off_track", "status", "settle_time_s",
            "final_error_tracks", "off_track_peak_tracks"]


def controller_label(estimator: str, law: str, gamma: float, gain_uncertainty: float, delta_tracks: float,
                     lowpass_hz: float) -> str:
    """What runs, in words: the conventional estimator has no integral state and no
    discontinuous term whatever ``[population] law`` says; a law whose magnitude is zero
    (Eq. 42 with ``gamma = 0``, Eq. 41 with no gain uncertainty) adds nothing.

    Examples
    --------
    >>> controller_label("conventional", "eq42", 0.0, 0.3, 0.005, 2000.0)
    'conventional multi-rate estimator (K = 0, no discontinuous term)'
    >>> controller_label("vsme", "eq42", 0.0, 0.3, 0.005, 2000.0)
    'VSME: integral observer, no discontinuous term (Eq. 42 with gamma = 0)'
    >>> controller_label("vsme", "eq42", 0.5, 0.3, 0.005, 2000.0)
    'VSME: integral observer and the Eq. 42 term (gamma 0.5, delta 0.005 track, low-pass 2000 Hz)'
    """
    if estimator == "conventional":
        return "conventional multi-rate estimator (K = 0, no discontinuous term)"
    if law == "eq42" and gamma == 0.0:
        return "VSME: integral observer, no discontinuous term (Eq. 42 with gamma = 0)"
    if law == "eq41" and gain_uncertainty == 0.0:
        return "VSME: integral observer, no discontinuous term (Eq. 41 with no gain uncertainty)"
    if law == "none":
        return "VSME: integral observer, no discontinuous term"
    size = f"gamma {gamma:g}" if law == "eq42" else f"|Kr - Kf| / Kf {gain_uncertainty:g}"
    return (f"VSME: integral observer and the {'Eq. 42' if law == 'eq42' else 'Eq. 41'} term ({size}, delta "
            f"{delta_tracks:g} track, low-pass {lowpass_hz:g} Hz)")


def binomial(k: int, n: int) -> dict[str, Any]:
    """``{"failures", "seeks", "probability", "ci95"}`` with the Clopper-Pearson interval."""
    lo, hi = clopper_pearson(k, n)
    return {"failures": int(k), "seeks": int(n), "probability": (k / n) if n else None, "ci95": [lo, hi]}


def distance_edges(pop: Population) -> np.ndarray:
    """Decade edges over ``[distance_min, distance_max]`` (``|distance|``, tracks)."""
    lo, hi = pop.distance_min, pop.distance_max
    if lo == hi:
        return np.array([lo, hi])
    inner = [10.0**e for e in range(math.floor(math.log10(lo)) + 1, math.ceil(math.log10(hi)))]
    return np.array([lo] + [e for e in inner if lo < e < hi] + [hi])


def curve_edges(pop: Population, per_decade: int = CURVE_BINS_PER_DECADE) -> np.ndarray:
    """Log-spaced edges, ``per_decade`` per decade, over ``[distance_min, distance_max]``
    (tracks); the decade edges of :func:`distance_edges` are among them."""
    lo, hi = pop.distance_min, pop.distance_max
    if lo == hi:
        return np.array([lo, hi])
    k = np.arange(math.floor(per_decade * math.log10(lo)) + 1, math.ceil(per_decade * math.log10(hi)))
    inner = 10.0 ** (k / per_decade)
    return np.unique(np.r_[lo, inner[(inner > lo) & (inner < hi)], hi])


def gain_edges(pop: Population) -> np.ndarray:
    """Equal-width edges over the gain-factor range (one bin if it is a single value)."""
    lo, hi = pop.gain_factor
    return np.array([lo, hi]) if lo == hi else np.linspace(lo, hi, _GAIN_BINS + 1)


def describe_distance(pop: Population) -> dict[str, Any]:
    """The population's seek-distance distribution, as data and as one sentence."""
    law = {"uniform": "uniform", "log_uniform": "log-uniform"}[pop.distance]
    whole = ", rounded to whole tracks" if pop.whole_tracks else ""
    dirs = {"random": "random direction (half forward, half backward)", "forward": "forward only",
            "backward": "backward only"}[pop.direction]
    if pop.distance_min == pop.distance_max:
        text = f"|distance| {pop.distance_min:g} tracks, {dirs}"
    else:
        text = f"|distance| {law} on [{pop.distance_min:g}, {pop.distance_max:g}] tracks{whole}, {dirs}"
    return {"law": pop.distance, "min_tracks": pop.distance_min, "max_tracks": pop.distance_max,
            "whole_tracks": pop.whole_tracks, "direction": pop.direction, "text": text}


def bin_index(x: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """Bin of each value: ``[e_i, e_i+1)``, the last bin closed."""
    return np.clip(np.searchsorted(edges, x, side="right") - 1, 0, len(edges) - 2)


def _finite(x: float) -> float | None:
    return x if math.isfinite(x) else None


def settle_quantiles(counter: ValueCounter) -> dict[str, Any]:
    """``{"p50", "p99", "p99.9" (s, None = not settled), "not_settled"}`` of a counter."""
    keys, counts = counter.values()
    if counter.n == 0:
        return {name: None for name, _ in QUANTILES} | {"not_settled": 0}
    qs = counter.quantiles([q for _, q in QUANTILES])
    return {**{name: _finite(x) for (name, _), x in zip(QUANTILES, qs, strict=True)},
            "not_settled": int(counts[np.isinf(keys)].sum())}


@dataclass
class _Hist:
    """Counts of positive values over fixed log edges, with what falls outside stated."""

    edges: np.ndarray
    counts: np.ndarray = field(init=False)
    below: int = 0
    above: int = 0
    non_finite: int = 0

    def __post_init__(self) -> None:
        self.counts = np.zeros(self.edges.size - 1, np.int64)

    def add(self, x: np.ndarray) -> None:
        fin = np.isfinite(x)
        self.non_finite += int((~fin).sum())
        x = x[fin]
        self.below += int((x < self.edges[0]).sum())
        self.above += int((x > self.edges[-1]).sum())
        inside = x[(x >= self.edges[0]) & (x <= self.edges[-1])]
        self.counts += np.bincount(bin_index(inside, self.edges), minlength=self.counts.size)

    def as_dict(self) -> dict[str, Any]:
        return {"edges": self.edges.tolist(), "counts": self.counts.tolist(), "below": self.below,
                "above": self.above, "non_finite": self.non_finite}


@dataclass
class Collected:
    """What one streaming pass over a campaign gathers.

    Attributes
    ----------
    summary : dict
        The JSON summary (see :func:`summarize`).
    settle : ValueCounter
        Settle times (s) of every seek (``inf``: never settled).
    settle_by_distance : list of ValueCounter
        The same per distance decade.
    failure_sample : dict of ndarray
        ``distance`` (absolute distance), ``peak`` and ``final`` (absolute errors) in tracks of the
        first :data:`FAILURE_SAMPLE` failing seeks by seek id.
    """

    summary: dict[str, Any]
    settle: ValueCounter
    settle_by_distance: list[ValueCounter]
    failure_sample: dict[str, np.ndarray]


def collect(out: Path, manifest: dict[str, Any]) -> Collected:
    """One streaming pass over a complete campaign (every chunk of the manifest on disk).

    Parameters
    ----------
    out : Path
        Campaign directory.
    manifest : dict
        Its manifest (identity, seeks, chunk size, sessions).

    Returns
    -------
    Collected
    """
    camp = campaign_from_manifest(out, manifest, "--out")
    cfg, pop = camp.config, camp.population
    dedges, gedges, cedges = distance_edges(pop), gain_edges(pop), curve_edges(pop)
    nd, ng, nc = len(dedges) - 1, len(gedges) - 1, len(cedges) - 1
    d_n, d_k = np.zeros(nd, np.int64), np.zeros(nd, np.int64)
    g_n, g_k = np.zeros(ng, np.int64), np.zeros(ng, np.int64)
    c_n, c_k = np.zeros(nc, np.int64), np.zeros(nc, np.int64)
    t_counts: dict[float, list[int]] = {}
    x_counts: dict[tuple[int, float, int], list[int]] = {}  # (gain bin, temperature scale, decade) -> [seeks, fails]
    status = dict.fromkeys(STATUS_NAMES.values(), 0)
    settle = ValueCounter()
    settle_d = [ValueCounter() for _ in range(nd)]
    h_final, h_peak = _Hist(ERROR_EDGES_TRACKS), _Hist(ERROR_EDGES_TRACKS)
    sample: dict[str, list[np.ndarray]] = {"distance": [], "peak": [], "final": []}
    n_sample = 0
    n = k = 0
    for c in iter_batches(camp, _COLUMNS):
        off = c["off_track"].astype(bool)
        n += off.size
        k += int(off.sum())
        dist = np.abs(c["distance_tracks"])
        di = bin_index(dist, dedges)
        d_n += np.bincount(di, minlength=nd)
        d_k += np.bincount(di[off], minlength=nd)
        ci = bin_index(dist, cedges)
        c_n += np.bincount(ci, minlength=nc)
        c_k += np.bincount(ci[off], minlength=nc)
        gi = bin_index(c["gain_factor"], gedges)
        g_n += np.bincount(gi, minlength=ng)
        g_k += np.bincount(gi[off], minlength=ng)
        for v in np.unique(c["temperature_scale"]).tolist():
            m = c["temperature_scale"] == v
            e = t_counts.setdefault(v, [0, 0])
            e[0] += int(m.sum())
            e[1] += int(off[m].sum())
            key = (gi[m] * nd + di[m]).astype(np.int64)
            kn = np.bincount(key, minlength=ng * nd)
            kk = np.bincount(key[off[m]], minlength=ng * nd)
            for q in np.nonzero(kn)[0].tolist():
                e2 = x_counts.setdefault((q // nd, v, q % nd), [0, 0])
                e2[0] += int(kn[q])
                e2[1] += int(kk[q])
        # codes checked, never clipped (the reader checked each chunk's column already)
        for name, count in count_status(c["status"], f"column 'status' of {out}").items():
            status[name] += count
        st = c["settle_time_s"]
        if np.isnan(st).any():
            raise ConfigError("--out", f"seek {int(c['seek_id'][np.isnan(st)][0])} of {out} has a NaN settle time")
        settle.add(st)
        for i in np.unique(di).tolist():
            settle_d[i].add(st[di == i])
        if off.any():
            fin, pk = np.abs(c["final_error_tracks"][off]), c["off_track_peak_tracks"][off]
            h_final.add(fin)
            h_peak.add(pk)
            take = min(FAILURE_SAMPLE - n_sample, int(off.sum()))
            if take > 0:
                sample["distance"].append(dist[off][:take])
                sample["peak"].append(pk[:take])
                sample["final"].append(fin[:take])
                n_sample += take

    def rows(edges: np.ndarray, nn: np.ndarray, kk: np.ndarray) -> list[dict[str, Any]]:
        return [{"lo": float(edges[i]), "hi": float(edges[i + 1]), **binomial(int(kk[i]), int(nn[i]))}
                for i in range(len(nn))]

    by_distance = rows(dedges, d_n, d_k)
    for r, counter in zip(by_distance, settle_d, strict=True):
        r["settle_time_s"] = settle_quantiles(counter)
    sessions = manifest.get("sessions", [])
    wall = sum(float(s.get("wall_s", 0.0)) for s in sessions)
    computed = sum(int(s.get("seeks_computed", 0)) for s in sessions)
    last = sessions[-1] if sessions else {}
    v, sk = cfg.vsm, cfg.seek
    ident = manifest["identity"]
    summary = {
        "seeks": n,
        "seed": camp.seed,
        "fingerprint": camp.fingerprint,
        "vsme_version": ident.get("vsme_version"),
        "config": {"source": manifest.get("config_source"), "overrides": manifest.get("config_overrides", {})},
        "population": pop.describe(),
        "distance_distribution": describe_distance(pop),
        "controller": {"estimator": pop.estimator, "law": pop.law, "gamma": v.gamma, "delta_tracks": v.delta,
                       "lowpass_hz": v.lowpass_hz, "integral_hz": cfg.estimator.integral_hz,
                       "label": controller_label(pop.estimator, pop.law, v.gamma, v.gain_uncertainty, v.delta,
                                                 v.lowpass_hz)},
        "seek_test": {"settle_window_tracks": sk.settle_window_tracks, "settle_hold_s": sk.settle_hold_s,
                      "off_track_window_tracks": sk.off_track_window_tracks,
                      "off_track_timeout_s": sk.off_track_timeout_s, "off_track_hold_s": sk.off_track_hold_s},
        "off_track": binomial(k, n),
        "off_track_by": {
            "distance_tracks": by_distance,
            "gain_factor": rows(gedges, g_n, g_k),
            "temperature": [{"scale": s, "label": pop.temperature_label(s), **binomial(e[1], e[0])}
                            for s, e in sorted(t_counts.items())],
            # the robustness matrix of one campaign: gain bin x temperature x distance decade
            "cells": [{"gain_lo": float(gedges[gq]), "gain_hi": float(gedges[gq + 1]), "temperature_scale": t,
                       "temperature": pop.temperature_label(t), "lo": float(dedges[dq]), "hi": float(dedges[dq + 1]),
                       **binomial(e[1], e[0])} for (gq, t, dq), e in sorted(x_counts.items())],
        },
        "off_track_curve": {"bins_per_decade": CURVE_BINS_PER_DECADE, "rows": rows(cedges, c_n, c_k)},
        "settle_time_s": settle_quantiles(settle),
        "failures": {"seeks": k, "final_error_abs_tracks": h_final.as_dict(), "peak_error_tracks": h_peak.as_dict(),
                     "scatter_seeks": n_sample},
        "status": status,
        "throughput": {
            "seeks_per_s": (computed / wall) if wall > 0 else None,
            "seeks_computed": computed,
            "wall_s": wall,
            "sessions": len(sessions),
            "last_session": last,
        },
    }
    fs = {key: (np.concatenate(parts) if parts else np.zeros(0)) for key, parts in sample.items()}
    return Collected(summary, settle, settle_d, fs)


def summarize(out: Path, manifest: dict[str, Any]) -> dict[str, Any]:
    """Summary of a complete campaign (every chunk of the manifest on disk and valid).

    Parameters
    ----------
    out : Path
        Campaign directory.
    manifest : dict
        Its manifest (identity, seeks, chunk size, sessions).

    Returns
    -------
    dict
        JSON-ready; settle-time quantiles (s) are ``None`` where the head did not
        settle within the simulated record (``inf`` in the table). Each distance
        decade carries its own settle-time quantiles (``settle_time_s``).
    """
    return collect(out, manifest).summary


def _draw(col: Collected, d: Path) -> list[dict[str, str]]:
    """Write the figures of a summary into ``d``; returns ``[{"key", "file", "caption"}]``."""
    s = col.summary
    win = s["seek_test"]["off_track_window_tracks"]
    dd = s["distance_distribution"]
    figs = []
    f = d / FIGURES["distance"]
    cf.fig_rate_curve([{"label": f"{s['controller']['estimator']}, {s['seeks']} seeks",
                        "rows": s["off_track_curve"]["rows"]}], f, xlabel="|seek distance| (tracks, log scale)",
                      title=f"Off-track probability against seek distance ({CURVE_BINS_PER_DECADE} bins per decade; "
                            "band: 95 % Clopper-Pearson interval)", log_x=dd["min_tracks"] < dd["max_tracks"],
                      window_note=f", window +-{win:g} track")
    figs.append({"key": "distance", "file": f.name,
                 "caption": f"Off-track probability per |distance| bin ({CURVE_BINS_PER_DECADE} per decade), with its "
                            f"95 % Clopper-Pearson interval as a band; {dd['text']}."})
    rows = s["off_track_by"]["distance_tracks"]
    series = [{"label": "all seeks", "values": col.settle.values()[0], "counts": col.settle.values()[1], "bold": True,
               "quantiles": {k: s["settle_time_s"][k] for k, _ in QUANTILES}}]
    if len(rows) > 1:
        series += [{"label": f"{r['lo']:g} - {r['hi']:g} tracks", "values": c.values()[0], "counts": c.values()[1]}
                   for r, c in zip(rows, col.settle_by_distance, strict=True)]
    f = d / FIGURES["settle"]
    cf.fig_settle_cdf(series, f, title="Settle time (within +-%g track for %g ms), all seeks and per distance decade"
                      % (s["seek_test"]["settle_window_tracks"], 1e3 * s["seek_test"]["settle_hold_s"]))
    figs.append({"key": "settle", "file": f.name,
                 "caption": "Share of seeks settled against settle time from the seek start (log scale), all seeks "
                            "(black, quantiles marked) and per distance decade; a curve ends below 1 by the share of "
                            "seeks that never settled within the record."})
    panels = []
    g, t = s["off_track_by"]["gain_factor"], s["off_track_by"]["temperature"]
    if len(g) > 1:
        panels.append({"xlabel": "VCM gain factor", "labels": [f"{r['lo']:.3g}-{r['hi']:.3g}" for r in g], "rows": g})
    if len(t) > 1:
        panels.append(
            {
                "xlabel": "temperature (friction scale)",
                "labels": [f"{r['label']} ({r['scale']:g})" for r in t],
                "rows": t,
            }
        )
    if panels:
        f = d / FIGURES["conditions"]
        cf.fig_rate_conditions(panels, f, title="Off-track probability by condition (95 % Clopper-Pearson intervals)")
        figs.append({"key": "conditions", "file": f.name,
                     "caption": "Off-track probability by VCM gain factor and temperature, where they vary, with "
                                "failures / seeks above each interval."})
    cells = s["off_track_by"]["cells"]
    if len(g) > 1 or len(t) > 1:
        from ..report.robustness_figures import fig_campaign_cells

        f = d / FIGURES["cells"]
        fig_campaign_cells(cells, f, title="Off-track probability per VCM gain bin x distance decade, per temperature "
                                           "(failures / seeks in each cell)")
        figs.append({"key": "conditions", "file": f.name,
                     "caption": "The campaign's robustness matrix: off-track probability (colour) and failures / "
                                "seeks per VCM gain bin x distance decade, one panel per temperature."})
    fl = s["failures"]
    if fl["seeks"]:
        f = d / FIGURES["failures"]
        shown = ("all" if fl["scatter_seeks"] == fl["seeks"] else
                 f"the first {fl['scatter_seeks']} by seek id of {fl['seeks']}")
        cf.fig_failures(
            col.failure_sample,
            {"peak": fl["peak_error_tracks"], "final": fl["final_error_abs_tracks"]},
            f,
            window_tracks=win,
            title=f"The {fl['seeks']} failing seeks: peak error in the off-track test and final error",
        )
        figs.append({"key": "failures", "file": f.name,
                     "caption": f"Failing seeks: peak |error| over the off-track test interval and |final error| "
                                f"against |distance| (scatter: {shown} failing seeks), and their histograms over every "
                                "failing seek (counts outside the axis stated in the legend)."})
    return figs


def write_summary(out: Path, manifest: dict[str, Any]) -> dict[str, Any]:
    """Write ``summary.json``, the figures and ``summary.html`` of a complete campaign.

    Every file is written atomically (the figures are drawn in a temporary directory
    inside ``out`` and renamed into place); figure files of :data:`FIGURES` that this
    summary does not draw are removed. Returns the summary, with ``figures``.
    """
    out = Path(out)
    col = collect(out, manifest)
    figs = store.publish_figures(out, lambda d: _draw(col, d), FIGURES.values(), "summary.json")
    summary = {**col.summary, "figures": figs}
    store.atomic_write_json(out / "summary.json", summary)
    store.atomic_write_bytes(out / "summary.html", render_html(summary).encode())
    return summary


def render_html(s: dict[str, Any], title: str = "vsme campaign") -> str:
    """A self-contained HTML page of a summary (figures referenced beside it)."""
    from .pages import summary_document

    return summary_document(s, title).html()
