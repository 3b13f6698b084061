"""Paired comparison of two campaigns over the same seeks (two controllers, same drives).

Two campaigns with the same ``[population]`` (estimator and law aside: they choose
the controller), the same seed and the same number of seeks hold the same seeks: a
seek's distance, gain, temperature, friction and noise are functions of
``(seed, seek id)`` only. :func:`compare_campaigns` streams both tables side by side
(:func:`~vsme.campaign.reader.iter_paired`: bounded batches, aligned by seek id,
every per-seek parameter checked equal) and keeps only counts per bin, so its
memory does not grow with the number of seeks. Per bin (distance decade, gain bin
or temperature) and overall:

* both off-track probabilities with 95 % Clopper-Pearson intervals; the paired
  difference ``p_B - p_A`` and the exact two-sided McNemar test on the discordant
  seeks (:func:`~vsme.campaign.paired.mcnemar_exact`);
* on the seeks that settled in both, the settle-time difference ``B - A``: the
  Wilcoxon signed-rank test (:func:`~vsme.campaign.paired.wilcoxon_counts`) and the
  estimate that goes with it, the Hodges-Lehmann shift with its distribution-free
  95 % interval (:func:`~vsme.campaign.paired.hodges_lehmann`); differences are counted at a
  resolution of :data:`SETTLE_RESOLUTION_S` (settle times lie on the control-update
  grid, 22.2 us on the default drive). Seeks that never settled in one or both are
  left out of that test and counted: settled in A only, in B only, in neither, with
  an exact McNemar test of the first two;
* a verdict, ``"a_better"``, ``"b_better"`` or ``"no_difference"``, at level
  :data:`LEVEL` after Holm's correction over the bins (:func:`~vsme.campaign.paired.holm`);
  the overall row is a single test at that level. A significant difference smaller
  than the practical threshold (:data:`PRACTICAL_PROBABILITY` of the seeks for the
  off-track probability, :data:`PRACTICAL_SETTLE_S` for the settle time; both
  configurable) is ``"no_practical_difference"``: with a million seeks a shift of one
  control update is significant, and no reason to prefer a controller.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .._errors import ConfigError, ParameterError
from .._paths import output_dir
from .._validate import as_float
from ..report import campaign_figures as cf
from ..stats import ValueCounter, clopper_pearson
from . import store
from .paired import hodges_lehmann, holm, mcnemar_exact, median_counts, wilcoxon_counts
from .reader import Campaign, iter_paired, open_campaign
from .summary import (
    QUANTILES,
    bin_index,
    controller_label,
    curve_edges,
    describe_distance,
    distance_edges,
    gain_edges,
    settle_quantiles,
)

__all__ = [
    "compare_campaigns",
    "write_comparison",
    "Comparison",
    "check_pair",
    "population_differences",
    "config_differences",
    "BY",
    "LEVEL",
    "SETTLE_RESOLUTION_S",
    "PRACTICAL_PROBABILITY",
    "PRACTICAL_SETTLE_S",
    "FIGURES",
]

#: ``--by`` choices and the column each bins on.
BY = {"distance": "distance_tracks", "gain": "gain_factor", "temperature": "temperature_scale"}
#: Family-wise level of the per-bin verdicts (Holm over the bins).
LEVEL = 0.05
#: Resolution at which paired settle-time differences are counted (s).
SETTLE_RESOLUTION_S = 1e-9
#: Smallest off-track probability difference ``|p_B - p_A|`` that counts as a practical
#: difference (half a percentage point of the seeks).
PRACTICAL_PROBABILITY = 0.005
#: Smallest settle-time difference (Hodges-Lehmann estimate, s) that counts as a
#: practical difference (50 us: two control updates of the preset's 22.2 us).
PRACTICAL_SETTLE_S = 5e-5
#: Figure files beside ``compare.html``.
FIGURES = {"bins": "compare_bins.png", "settle": "compare_settle_cdf.png", "distance": "compare_offtrack_distance.png"}
#: Keys of ``[population]`` that choose the controller, not the seeks.
CONTROLLER_KEYS = ("estimator", "law")
_LABEL = {"distance": "|distance| (tracks)", "gain": "VCM gain factor", "temperature": "temperature (friction scale)"}


def population_differences(a: Campaign, b: Campaign) -> list[str]:
    """What makes the seeks of two campaigns differ: ``[population]`` keys (estimator
    and law excepted), the drive keys the population takes values from, the seed and
    the number of seeks; ``[]`` when they hold the same seeks.

    Returns
    -------
    list of str
        ``"population.distance: A 'uniform', B 'log_uniform'"`` and the like.
    """
    out = []
    if a.seed != b.seed:
        out.append(f"seed: A {a.seed}, B {b.seed}")
    if a.seeks != b.seeks:
        out.append(f"seeks: A {a.seeks}, B {b.seeks}")
    pa, pb = a.config.population, b.config.population
    for k in sorted(set(pa) | set(pb)):
        if k not in CONTROLLER_KEYS and pa.get(k) != pb.get(k):
            out.append(f"population.{k}: A {pa.get(k)!r}, B {pb.get(k)!r}")
    qa, qb = a.population, b.population
    if qa.distance_max != qb.distance_max and pa.get("distance_max_tracks") == pb.get("distance_max_tracks"):
        out.append(f"drive.stroke_tracks (the longest seek): A {a.config.drive.stroke_tracks!r}, "
                   f"B {b.config.drive.stroke_tracks!r}")
    if qa.special_scale != qb.special_scale and qa.temperature in ("special", "mixed"):
        out.append(f"drive.special_scale (the special temperature): A {qa.special_scale!r}, B {qb.special_scale!r}")
    return out


def check_pair(dir_a: str | Path, dir_b: str | Path) -> tuple[Campaign, Campaign]:
    """Open two complete campaigns and check they hold the same seeks.

    Raises
    ------
    ConfigError
        Either is no complete campaign, or :func:`population_differences` is not empty
        (one line naming every difference).
    """
    a, b = open_campaign(dir_a, "DIR_A"), open_campaign(dir_b, "DIR_B")
    diffs = population_differences(a, b)
    if diffs:
        raise ConfigError("DIR_B", f"{b.path} does not hold the same seeks as {a.path}: " + "; ".join(diffs))
    return a, b


def config_differences(a: Campaign, b: Campaign) -> list[dict[str, Any]]:
    """Every configuration key whose value differs (``[{"key", "a", "b"}]``), the
    vsme version included: what the comparison compares."""
    ca, cb = a.manifest["identity"]["config"], b.manifest["identity"]["config"]
    out = []
    for sec in sorted(set(ca) | set(cb)):
        sa, sb = ca.get(sec, {}), cb.get(sec, {})
        for k in sorted(set(sa) | set(sb)):
            if sa.get(k, "<unset>") != sb.get(k, "<unset>"):
                out.append({"key": f"{sec}.{k}", "a": sa.get(k, "<unset>"), "b": sb.get(k, "<unset>")})
    va, vb = a.manifest["identity"].get("vsme_version"), b.manifest["identity"].get("vsme_version")
    if va != vb:
        out.append({"key": "vsme_version", "a": va, "b": vb})
    return out


def _temperatures(c: Campaign) -> list[float]:
    p = c.population
    if p.temperature == "normal":
        return [1.0]
    if p.temperature == "special":
        return [p.special_scale]
    if p.temperature == "mixed":
        return sorted({1.0, p.special_scale})
    return [float(p.temperature)]


@dataclass
class _Bins:
    """Paired counts of one set of bins."""

    n: np.ndarray
    a_fail: np.ndarray
    b_fail: np.ndarray
    a_only: np.ndarray
    b_only: np.ndarray
    settled_a_only: np.ndarray
    settled_b_only: np.ndarray
    settled_neither: np.ndarray
    diff_ns: list[ValueCounter]
    a_settle: list[ValueCounter]
    b_settle: list[ValueCounter]

    @classmethod
    def zeros(cls, nb: int) -> _Bins:
        def z() -> np.ndarray:
            return np.zeros(nb, np.int64)

        def counters() -> list[ValueCounter]:
            return [ValueCounter() for _ in range(nb)]

        return cls(z(), z(), z(), z(), z(), z(), z(), z(), counters(), counters(), counters())

    def add(self, idx: np.ndarray, xa: dict[str, np.ndarray], xb: dict[str, np.ndarray]) -> None:
        nb = self.n.size
        fa, fb = xa["off_track"].astype(bool), xb["off_track"].astype(bool)
        count = lambda m: np.bincount(idx[m], minlength=nb)  # noqa: E731
        self.n += np.bincount(idx, minlength=nb)
        self.a_fail += count(fa)
        self.b_fail += count(fb)
        self.a_only += count(fa & ~fb)
        self.b_only += count(fb & ~fa)
        sa, sb = xa["settle_time_s"], xb["settle_time_s"]
        if np.isnan(sa).any() or np.isnan(sb).any():
            raise ConfigError("DIR_A" if np.isnan(sa).any() else "DIR_B", "a settle time is NaN in the table")
        ea, eb = np.isfinite(sa), np.isfinite(sb)
        self.settled_a_only += count(ea & ~eb)
        self.settled_b_only += count(eb & ~ea)
        self.settled_neither += count(~ea & ~eb)
        both = ea & eb
        d = np.rint((sb[both] - sa[both]) / SETTLE_RESOLUTION_S)
        ib = idx[both]
        for i in np.unique(ib).tolist():
            m = ib == i
            self.diff_ns[i].add(d[m])
            self.a_settle[i].add(sa[both][m])
            self.b_settle[i].add(sb[both][m])


def _bin_result(bs: _Bins, i: int, lo: float, hi: float, label: str) -> dict[str, Any]:
    n = int(bs.n[i])
    ka, kb = int(bs.a_fail[i]), int(bs.b_fail[i])
    ao, bo = int(bs.a_only[i]), int(bs.b_only[i])
    dv, dc = bs.diff_ns[i].values()
    settle: dict[str, Any] = {"both_settled": int(dc.sum())}
    if dc.sum() > 0:
        w = wilcoxon_counts(dv, dc)
        est, ci = hodges_lehmann(dv, dc)
        av, ac = bs.a_settle[i].values()
        bv, bc = bs.b_settle[i].values()
        settle.update({"a_median_s": median_counts(av, ac), "b_median_s": median_counts(bv, bc),
                       "difference_s": est * SETTLE_RESOLUTION_S,
                       "ci95_s": None if ci is None else [ci[0] * SETTLE_RESOLUTION_S, ci[1] * SETTLE_RESOLUTION_S],
                       "wilcoxon_r_plus": w.r_plus, "wilcoxon_r_minus": w.r_minus, "nonzero_differences": w.n,
                       "wilcoxon_method": w.method, "p_value": w.pvalue})
    else:
        settle.update({"a_median_s": None, "b_median_s": None, "difference_s": None, "ci95_s": None,
                       "wilcoxon_r_plus": 0.0, "wilcoxon_r_minus": 0.0, "nonzero_differences": 0,
                       "wilcoxon_method": "none", "p_value": 1.0})
    sa, sb = int(bs.settled_a_only[i]), int(bs.settled_b_only[i])
    settle["never_settled"] = {"a_only": sb, "b_only": sa, "both": int(bs.settled_neither[i]),
                               "p_value": mcnemar_exact(sb, sa)}
    return {
        "lo": lo,
        "hi": hi,
        "label": label,
        "seeks": n,
        "a_failures": ka,
        "a_seeks": n,
        "a_probability": ka / n if n else None,
        "a_ci95": list(clopper_pearson(ka, n)),
        "b_failures": kb,
        "b_seeks": n,
        "b_probability": kb / n if n else None,
        "b_ci95": list(clopper_pearson(kb, n)),
        "difference": (kb - ka) / n if n else None,
        "a_only": ao,
        "b_only": bo,
        "p_value": mcnemar_exact(ao, bo),
        "settle": settle,
    }


def _verdicts(bins: list[dict[str, Any]], level: float, correct: bool, practical: dict[str, float]) -> None:
    p = holm([b["p_value"] for b in bins]) if correct else [b["p_value"] for b in bins]
    ps = holm([b["settle"]["p_value"] for b in bins]) if correct else [b["settle"]["p_value"] for b in bins]
    for b, q, qs in zip(bins, p, ps, strict=True):
        b["p_holm"] = q
        small = b["difference"] is None or abs(b["difference"]) < practical["probability"]
        b["verdict"] = ("no_difference" if q >= level else "no_practical_difference" if small
                        else "a_better" if b["a_failures"] < b["b_failures"] else "b_better")
        s = b["settle"]
        s["p_holm"] = qs
        small = s["difference_s"] is None or abs(s["difference_s"]) < practical["settle_s"]
        s["verdict"] = ("no_difference" if qs >= level else "no_practical_difference" if small
                        else "a_better" if s["wilcoxon_r_plus"] > s["wilcoxon_r_minus"] else "b_better")


def _side(c: Campaign) -> dict[str, Any]:
    v = c.config.vsm
    m = c.manifest
    return {"dir": str(c.path), "estimator": c.population.estimator, "law": c.population.law,
            "label": controller_label(c.population.estimator, c.population.law, v.gamma, v.gain_uncertainty, v.delta,
                                      v.lowpass_hz), "gamma": v.gamma,
            "delta_tracks": v.delta, "lowpass_hz": v.lowpass_hz, "integral_hz": c.config.estimator.integral_hz,
            "fingerprint": c.fingerprint, "vsme_version": m["identity"].get("vsme_version"),
            "config_source": m.get("config_source"), "config_overrides": m.get("config_overrides")}


@dataclass
class Comparison:
    """Outcome of :func:`compare_campaigns`.

    Attributes
    ----------
    result : dict
        The ``compare.json`` object: ``overall`` and ``bins`` (each with ``lo``, ``hi``,
        ``a_failures``, ``a_seeks``, ``b_failures``, ``b_seeks``, ``p_value``,
        ``p_holm``, ``verdict`` and ``settle``), the two sides, the population and the
        method, all stated.
    settle_a, settle_b : ValueCounter
        Settle times (s, ``inf`` = never settled) of every seek of A and of B.
    curve : dict or None
        With ``by="distance"``: off-track rows of A and B in finer distance bins (figure).
    """

    result: dict[str, Any]
    settle_a: ValueCounter
    settle_b: ValueCounter
    curve: dict[str, list[dict[str, Any]]] | None


def compare_campaigns(dir_a: str | Path, dir_b: str | Path, by: str = "distance", level: float = LEVEL, *,
                      practical_probability: float = PRACTICAL_PROBABILITY,
                      practical_settle_s: float = PRACTICAL_SETTLE_S) -> Comparison:
    """Compare two complete campaigns over the same seeks, per bin and overall.

    Parameters
    ----------
    dir_a, dir_b : path
        Campaign directories (controllers A and B).
    by : {"distance", "gain", "temperature"}
        Bins: ``|distance|`` decades, VCM gain-factor bins (as in ``summary.json``) or
        the population's temperatures.
    level : float
        Family-wise level of the verdicts, in (0, 1).
    practical_probability : float
        Smallest ``|p_B - p_A|`` (a fraction of the seeks, in [0, 1]) that makes a
        significant off-track difference a verdict for one side.
    practical_settle_s : float
        Smallest ``|B - A|`` settle-time estimate (s, >= 0) that makes a significant
        settle-time difference a verdict for one side.

    Returns
    -------
    Comparison

    Raises
    ------
    ConfigError
        A directory holds no complete campaign, or the two do not hold the same seeks
        (the message names the differing ``[population]`` keys, seed or seek count,
        or the first seek whose parameters differ).
    ParameterError
        Bad ``by`` or ``level``.
    """
    if by not in BY:
        raise ParameterError("--by", f"expected one of {', '.join(BY)}, got {by!r}")
    level = as_float(level, "level", lo=0.0, hi=1.0, lo_open=True, hi_open=True)
    practical = {"probability": as_float(practical_probability, "--practical-points", lo=0.0, hi=1.0),
                 "settle_s": as_float(practical_settle_s, "--practical-ms", lo=0.0, hi=1e3)}
    a, b = check_pair(dir_a, dir_b)
    pop = a.population
    col = BY[by]
    if by == "distance":
        edges = distance_edges(pop)
        bounds = [(float(edges[i]), float(edges[i + 1])) for i in range(edges.size - 1)]
        labels = [f"{lo:g} - {hi:g}" for lo, hi in bounds]
    elif by == "gain":
        edges = gain_edges(pop)
        bounds = [(float(edges[i]), float(edges[i + 1])) for i in range(edges.size - 1)]
        labels = [f"{lo:.4g} - {hi:.4g}" for lo, hi in bounds]
    else:
        temps = _temperatures(a)
        t_arr = np.array(temps)
        bounds = [(t, t) for t in temps]
        labels = [f"{pop.temperature_label(t)} ({t:g})" for t in temps]
    bins, overall = _Bins.zeros(len(bounds)), _Bins.zeros(1)
    cedges = curve_edges(pop)
    curve_n = np.zeros(cedges.size - 1, np.int64)
    curve_k = {"a": np.zeros(cedges.size - 1, np.int64), "b": np.zeros(cedges.size - 1, np.int64)}
    settle_a, settle_b = ValueCounter(), ValueCounter()
    for xa, xb in iter_paired(a, b, ["off_track", "settle_time_s"]):
        x = xa[col]
        if by == "temperature":
            idx = np.minimum(np.searchsorted(t_arr, x), t_arr.size - 1)
            bad = t_arr[idx] != x
            if bad.any():
                raise ConfigError("DIR_A", f"seek {int(xa['seek_id'][bad][0])} has temperature scale "
                                           f"{float(x[bad][0])!r}, not one of the population's {temps}")
        else:
            idx = bin_index(np.abs(x) if by == "distance" else x, edges)
        bins.add(idx, xa, xb)
        overall.add(np.zeros(idx.size, np.int64), xa, xb)
        settle_a.add(xa["settle_time_s"])
        settle_b.add(xb["settle_time_s"])
        if by == "distance":
            ci = bin_index(np.abs(x), cedges)
            curve_n += np.bincount(ci, minlength=curve_n.size)
            for side, xs in (("a", xa), ("b", xb)):
                curve_k[side] += np.bincount(ci[xs["off_track"].astype(bool)], minlength=curve_n.size)
    rows = [_bin_result(bins, i, lo, hi, lab) for i, ((lo, hi), lab) in enumerate(zip(bounds, labels, strict=True))]
    _verdicts(rows, level, correct=True, practical=practical)
    lo_all, hi_all = bounds[0][0], bounds[-1][1]
    ov = _bin_result(overall, 0, lo_all, hi_all, "all")
    _verdicts([ov], level, correct=False, practical=practical)
    result = {
        "a": _side(a), "b": _side(b),
        "by": by, "bin_variable": _LABEL[by],
        "seeks": a.seeks, "seed": a.seed, "population": pop.describe(), "distance_distribution": describe_distance(pop),
        "differences": config_differences(a, b),
        "level": level, "correction": "holm", "bins_tested": len(rows), "practical": practical,
        "method": {
            "off_track": "exact two-sided McNemar test on the discordant seeks (A fails and B not, B fails and A not): "
                         "scipy.stats.binomtest(a_only, a_only + b_only, 0.5); probabilities with 95 % Clopper-Pearson "
                         "intervals; difference = p_B - p_A",
            "settle": "seeks settled in both: Wilcoxon signed-rank test of the paired differences B - A (zeros "
                      "dropped, two-sided; the numbers of scipy.stats.wilcoxon) and the Hodges-Lehmann estimate of "
                      "the difference (median of the Walsh averages) with its distribution-free 95 % interval "
                      "(Walsh-average order statistics at the signed-rank critical value: exact up to 50 seeks, "
                      "normal approximation above; approximate under ties); differences counted at 1 ns; "
                      "a_median_s, b_median_s: medians of A and of B over the same seeks",
            "never_settled": "seeks that never settled within the record in A or in B are left out of the settle-time "
                             "test and counted (never_settled: a_only, b_only, both), with an exact McNemar test of "
                             "a_only against b_only",
            "p_values": "float64: a p-value below about 1e-308 is stored as 0 (the page and the table print <1e-300)",
            "verdict": f"a_better / b_better when the Holm-adjusted p-value (over the {len(rows)} bins) is below "
                       f"{level:g}, by the side with fewer failures (settle: the side whose settle times are shorter "
                       "by signed ranks), and the difference is at least the practical threshold "
                       f"({100 * practical['probability']:g} percentage points of the seeks; "
                       f"{1e3 * practical['settle_s']:g} ms of settle time, Hodges-Lehmann estimate): "
                       "no_practical_difference when it is significant but smaller, no_difference when it is not "
                       "significant; the overall row is one test at the same level, not adjusted",
        },
        "overall": ov,
        "bins": rows,
        "settle_quantiles_s": {"a": settle_quantiles(settle_a), "b": settle_quantiles(settle_b)},
    }
    curve = None
    if by == "distance":
        curve = {}
        for side in ("a", "b"):
            curve[side] = [{"lo": float(cedges[i]), "hi": float(cedges[i + 1]), "failures": int(curve_k[side][i]),
                            "seeks": int(curve_n[i]),
                            "probability": (int(curve_k[side][i]) / int(curve_n[i])) if curve_n[i] else None,
                            "ci95": list(clopper_pearson(int(curve_k[side][i]), int(curve_n[i])))}
                           for i in range(curve_n.size)]
    return Comparison(result, settle_a, settle_b, curve)


def _name(side: dict[str, Any], tag: str) -> str:
    return f"{tag} ({side['estimator']})"


def _draw(cmp: Comparison, d: Path) -> list[dict[str, str]]:
    r = cmp.result
    na, nb = _name(r["a"], "A"), _name(r["b"], "B")
    figs = []
    f = d / FIGURES["bins"]
    cf.fig_compare_bins(r["bins"], [b["label"] for b in r["bins"]], f, names=(na, nb), xlabel=r["bin_variable"],
                        title=f"{na} against {nb}, the same {r['seeks']} seeks\noff-track probability (95 % "
                              f"intervals, verdicts at {r['level']:g} after Holm) and paired settle-time difference")
    figs.append({"key": "bins", "file": f.name,
                 "caption": f"Per bin: off-track probability of A and B with 95 % Clopper-Pearson intervals and the "
                            f"verdict of the exact McNemar test (Holm over {len(r['bins'])} bins, level "
                            f"{r['level']:g}); below, the settle-time difference B - A on the seeks settled in both "
                            "(Hodges-Lehmann estimate, 95 % distribution-free interval)."})
    if cmp.curve is not None:
        f = d / FIGURES["distance"]
        dd = r["distance_distribution"]
        cf.fig_rate_curve([{"label": na, "rows": cmp.curve["a"]}, {"label": nb, "rows": cmp.curve["b"]}], f,
                          xlabel="|seek distance| (tracks, log scale)", log_x=dd["min_tracks"] < dd["max_tracks"],
                          title="Off-track probability against seek distance, both controllers (bands: 95 % "
                                "Clopper-Pearson)")
        figs.append({"key": "distance", "file": f.name,
                     "caption": f"Off-track probability of A and B in finer |distance| bins, with 95 % intervals as "
                                f"bands; {dd['text']}."})
    f = d / FIGURES["settle"]
    series = []
    for name, counter in ((na, cmp.settle_a), (nb, cmp.settle_b)):
        v, c = counter.values()
        series.append({"label": name, "values": v, "counts": c, "bold": False,
                       "quantiles": settle_quantiles(counter)})
    cf.fig_settle_cdf(series, f, title="Settle time of both controllers, all seeks")
    figs.append({"key": "settle", "file": f.name,
                 "caption": "Share of seeks settled against settle time (log scale), A and B over all seeks; a curve "
                            "ends below 1 by the share that never settled within the record. Quantiles "
                            + ", ".join(q for q, _ in QUANTILES) + " are in compare.json."})
    return figs


def write_comparison(cmp: Comparison, out: str | Path) -> dict[str, Any]:
    """Write ``compare.json``, the figures and ``compare.html`` into ``out`` (created).

    Returns the ``compare.json`` object, with ``figures``.

    Raises
    ------
    ConfigError
        ``out`` cannot be written (names ``--out``).
    """
    from .pages import compare_document

    o = output_dir(out, "--out")
    figs = store.publish_figures(o, lambda d: _draw(cmp, d), FIGURES.values(), "compare.json")
    res = {**cmp.result, "figures": figs}
    store.atomic_write_json(o / "compare.json", res)
    store.atomic_write_bytes(o / "compare.html", compare_document(res).html().encode())
    return res
