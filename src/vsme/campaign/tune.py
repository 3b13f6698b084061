"""Automatic tuning of the discontinuous term: successive halving with common random numbers.

The paper tuned ``gamma`` and ``delta`` "by trial and error" (Sec. 3.2). Here the
tool searches ``gamma``, ``delta`` and the low-pass cut-off of ``v'`` (optionally the
estimator's integral pole) across the drive population the controller must hold for:
every candidate runs the configured population's seeks (its distances, directions,
noise) on every cell of ``[design_population]`` (each gain point x temperature x
friction level), and the objective is the population's verdict on its per-cell
failure counts (the worst cell, or ``[design_population] quantile``;
:meth:`vsme.design.population.DesignPopulation.judge`), ties broken by the failures
over all cells, then the settle-time p99 (then by the median off-track peak, which
still orders candidates when every seek fails, e.g. while calibrating). A budget
counts every simulated seek, so each seek id costs one seek per cell.

Method, and why
---------------
* **Candidates**: a Latin hypercube in log space over the ``[tune]`` ranges (the
  parameters act multiplicatively and span decades), plus the settings
  ``vsme reproduce`` uses (``[vsm]`` of the configuration), so the search can never
  do worse than them on its own data.
* **Common random numbers**: every candidate is run on the *same* seek ids, i.e.
  the same distances, drives and noise sequences. Differences between candidates
  are then differences of the controller, not of luck, and paired comparisons are
  far more powerful than unpaired ones (most seeks fail or pass for all candidates).
* **Successive halving** (Jamieson & Talwalkar 2016; the inner loop of Hyperband, Li
  et al. 2018): the budget is split evenly over ``ceil(log_eta n)`` rungs; at each
  rung the survivors get more seeks (the earlier ones are reused, so a survivor's
  estimate sharpens), and the best ``1/eta`` by the objective go on. Rare failure
  rates need many seeks to resolve, so spending them only on the promising settings
  is what makes a budget of a few 1e4 seeks useful; there is no model of the
  response surface to mis-specify (the off-track probability of a nonlinear,
  quantised loop is discontinuous in the parameters).
* **Interval-aware promotion**: among the top ``1/eta``, a candidate is dropped
  early if a one-sided exact McNemar test on the paired seeks says it fails more
  often than the leader at level ``alpha``; its share of the budget goes to the
  others. When the leader is significantly better than every other candidate the
  search stops early and leaves the rest of its budget unspent (the report says so).
* **Validation**: the best and the reproduce settings are run again on a fresh,
  disjoint set of seek ids (from :data:`VALIDATION_OFFSET` on, same seed), with
  Clopper-Pearson intervals and the paired test between them: the search's own
  estimate of its winner is biased low (winner's curse); the validation one is not.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy.stats import qmc

from .._errors import ConfigError, ParameterError
from .._paths import output_dir
from .._progress import Progress
from .._validate import as_int
from .._version import __version__
from ..config.loader import Config
from ..stats import clopper_pearson, paired_worse_pvalue
from .backend import DEFAULT_SCHEDULER_TIMEOUT, Backend, make_backend
from .store import atomic_write_bytes, atomic_write_json
from .worker import ChunkTask, compute_chunk, prepare

__all__ = ["Candidate", "latin_candidates", "successive_halving", "Halving", "DriveObjective", "tune", "TuneResult",
           "render_report", "population_cells", "VALIDATION_OFFSET", "MAX_TUNE_BUDGET"]

#: First seek id of the validation set (the search uses ids from 0 up).
VALIDATION_OFFSET = 2**40
#: Largest ``--budget`` (seeks): every candidate's outcomes are held in memory (17
#: bytes per seek), and 10**7 seeks take about ten minutes on two cores.
MAX_TUNE_BUDGET = 10**7

Outcome = dict[str, np.ndarray]  # "fail" (bool), "settle" (s), "peak" (tracks), one entry per seek
Evaluate = Callable[[Sequence[int], int, int], dict[int, Outcome]]


@dataclass(frozen=True)
class Candidate:
    """One setting of the discontinuous term.

    Attributes
    ----------
    gamma : float
        Eq. 42 gain.
    delta_tracks : float
        Saturation width of the soft sign (tracks).
    lowpass_hz : float
        Cut-off of the low-pass on ``v'`` (Hz).
    integral_hz : float or None
        Estimator integral pole (Hz); ``None``: as configured.
    label : str
    """

    gamma: float
    delta_tracks: float
    lowpass_hz: float
    integral_hz: float | None = None
    label: str = ""

    def overrides(self) -> dict[str, dict[str, Any]]:
        """Config overrides that select this candidate."""
        o: dict[str, dict[str, Any]] = {"vsm": {"gamma": self.gamma, "delta": self.delta_tracks,
                                                "lowpass_hz": self.lowpass_hz}}
        if self.integral_hz is not None:
            o["estimator"] = {"integral_hz": self.integral_hz}
        return o

    def as_dict(self) -> dict[str, Any]:
        """The candidate's values as a JSON-ready dict."""
        return {"label": self.label, "gamma": self.gamma, "delta_tracks": self.delta_tracks,
                "lowpass_hz": self.lowpass_hz, "integral_hz": self.integral_hz}


def reproduce_candidate(cfg: Config) -> Candidate:
    """The settings ``vsme reproduce`` uses: ``[vsm]`` and ``[estimator]`` of ``cfg``."""
    return Candidate(float(cfg.vsm.gamma), float(cfg.vsm.delta), float(cfg.vsm.lowpass_hz),
                     float(cfg.estimator.integral_hz), "reproduce")


def _log_range(cfg: Config, key: str) -> tuple[float, float]:
    lo, hi = (float(x) for x in cfg.tune[key])
    if lo > hi:
        raise ConfigError(f"tune.{key}", f"expected [lo, hi] with lo <= hi, got [{lo:g}, {hi:g}]")
    return math.log(lo), math.log(hi)


def latin_candidates(cfg: Config, n: int, seed: int) -> list[Candidate]:
    """``n`` Latin-hypercube candidates in log space over the ``[tune]`` ranges.

    With the Eq. 41 law, ``gamma`` has no effect and keeps its configured value.
    """

    dims = ["delta_tracks", "lowpass_hz"]
    if (cfg.vsm.law if cfg.population.law is None else cfg.population.law) == "eq42":
        dims.insert(0, "gamma")
    if cfg.tune.integral_hz is not None:
        dims.append("integral_hz")
    bounds = [_log_range(cfg, d) for d in dims]
    u = qmc.LatinHypercube(d=len(dims), seed=np.random.default_rng([seed, 0x7475])).random(n)
    base = reproduce_candidate(cfg)
    out = []
    for i, row in enumerate(u):
        v = {d: float(np.exp(lo + (hi - lo) * x)) for d, (lo, hi), x in zip(dims, bounds, row, strict=True)}
        out.append(
            Candidate(
                gamma=v.get("gamma", base.gamma),
                delta_tracks=v["delta_tracks"],
                lowpass_hz=v["lowpass_hz"],
                integral_hz=v.get("integral_hz"),
                label=f"c{i + 1:03d}",
            )
        )
    return out


# ------------------------------------------------------------------ successive halving
def _quantile(x: np.ndarray, q: float) -> float:
    """``inverted_cdf`` quantile with NaN taken as ``+inf`` (worst); ``inf`` if empty."""
    if x.size == 0:
        return math.inf
    return float(np.quantile(np.where(np.isnan(x), np.inf, x), q, method="inverted_cdf"))


def _score(o: Outcome, quantile: float = 1.0) -> tuple[float, int, float, float]:
    """Objective of one candidate, lower is better: the ``quantile`` of its failure
    counts over the population's cells (``o["cell"]``, the cell of each seek; one cell
    without it), its failures over all cells, settle p99 and median off-track peak."""
    fail = o["fail"]
    cell = o.get("cell")
    if cell is None or cell.size == 0:
        per = np.array([np.count_nonzero(fail)], dtype=float)
    else:
        per = np.bincount(cell.astype(np.int64), weights=fail.astype(float))
    per = np.sort(per)
    judged = float(per[max(0, math.ceil(quantile * per.size) - 1)]) if per.size else 0.0
    return judged, int(np.count_nonzero(fail)), _quantile(o["settle"], 0.99), _quantile(o["peak"], 0.5)


@dataclass
class Halving:
    """Record of a successive-halving search.

    Attributes
    ----------
    best : int
        Index of the chosen candidate.
    rungs : list of dict
        Per rung: seeks per candidate (cumulative) and each candidate's failures,
        settle p99, median peak, whether it was promoted and the paired p-value
        against the leader.
    seeks_used : int
    """

    best: int
    rungs: list[dict[str, Any]] = field(default_factory=list)
    seeks_used: int = 0


def successive_halving(n: int, evaluate: Evaluate, budget: int, *, eta: int = 3, alpha: float = 0.05,
                       quantile: float = 1.0, cost: int = 1) -> Halving:
    """Successive halving over ``n`` candidates with common random numbers.

    Parameters
    ----------
    n : int
        Number of candidates (indices ``0 .. n - 1``), >= 1.
    evaluate : callable
        ``evaluate(candidates, start, stop)`` runs each listed candidate on seek ids
        ``start .. stop - 1`` (the same ids for all) and returns
        ``{candidate: {"fail": bool array, "settle": float array, "peak": float array}}``.
    budget : int
        Total seeks to spend (all candidates, all rungs).
    eta : int
        Reduction factor (>= 2): about ``1/eta`` of the candidates survive a rung.
    alpha : float
        Level of the paired exact test that drops a candidate significantly worse
        than the leader (0 disables it).
    quantile : float
        The population's quantile of a candidate's per-cell failures (``_score``).
    cost : int
        Seeks one seek id costs a candidate (one per cell of the population).

    Returns
    -------
    Halving
    """
    alive = list(range(n))
    data: dict[int, list[Outcome]] = {i: [] for i in alive}
    pos = 0
    spent = 0
    rec = Halving(best=0)
    while len(alive) > 1:
        rungs_left = max(1, math.ceil(math.log(len(alive)) / math.log(eta) - 1e-9))
        m = (budget - spent) // (rungs_left * len(alive) * cost)
        if m < 1:
            break
        res = evaluate(alive, pos, pos + m)
        for i in alive:
            data[i].append(res[i])
        pos += m
        spent += m * len(alive) * cost
        merged = {i: {k: np.concatenate([o[k] for o in data[i]]) for k in data[i][0]} for i in alive}
        scores = {i: _score(merged[i], quantile) for i in alive}
        order = sorted(alive, key=lambda i: (scores[i], i))
        leader = order[0]
        quota = 1 if len(alive) <= eta else math.ceil(len(alive) / eta)
        keep = []
        rows = []
        for rank, i in enumerate(order):
            p = 1.0 if i == leader else paired_worse_pvalue(merged[i]["fail"], merged[leader]["fail"])
            promoted = rank < quota and (i == leader or p >= alpha)
            if promoted:
                keep.append(i)
            judged, f, p99, pk = scores[i]
            rows.append({"candidate": i, "judged_failures": judged, "failures": f,
                         "p99_settle_s": p99 if math.isfinite(p99) else None,
                         "median_peak_tracks": pk if math.isfinite(pk) else None, "p_worse_than_leader": p,
                         "promoted": promoted})
        rec.rungs.append({"seeks_per_candidate": pos, "candidates": rows})
        alive = keep
    if len(alive) > 1:  # budget exhausted before one was left: best on what was seen
        merged = {
            i: {
                k: np.concatenate([o[k] for o in data[i]]) if data[i] else np.zeros(0)
                for k in ("fail", "settle", "peak", "cell")
            }
            for i in alive
        }
        alive = sorted(alive, key=lambda i: (_score(merged[i], quantile), i))[:1]
    rec.best = alive[0]
    rec.seeks_used = spent
    return rec


# ------------------------------------------------------------------ the drive objective
class DriveObjective:
    """Evaluates candidates on the configured population through a campaign backend,
    on every cell of the design population.

    Parameters
    ----------
    cfg : Config
        Base configuration (population, drive, design, ``[design_population]``).
    candidates : list of Candidate
    seed : int
    backend : Backend
    progress : callable, optional
        Called with the number of seeks just finished.
    """

    def __init__(self, cfg: Config, candidates: list[Candidate], seed: int, backend: Backend,
                 progress: Callable[[int], None] | None = None) -> None:
        self.candidates = candidates
        self.seed = seed
        self.backend = backend
        self.progress = progress
        self.version = __version__
        self.cells = population_cells(cfg)
        self._json: dict[tuple[int, int], str] = {}
        for i, c in enumerate(candidates):
            for j, cell in enumerate(self.cells):
                cc = cfg.with_overrides(**c.overrides()).with_overrides(population=cell)
                self._json[(i, j)] = prepare(cc)[0]  # validated here, not in a worker

    def __call__(self, cands: Sequence[int], start: int, stop: int) -> dict[int, Outcome]:
        """Outcomes of the candidates ``cands`` on seek ids ``start .. stop - 1`` of every
        cell, concatenated cell by cell (``cell``: the cell index of each entry)."""
        m = stop - start
        nc = len(self.cells)
        workers = max(1, int(getattr(self.backend, "workers", 1)))
        piece = int(min(m, max(32, min(4000, math.ceil(m * len(cands) * nc / (4 * workers))))))
        tasks = [ChunkTask(self._json[(i, j)], self.seed, a, min(a + piece, stop), self.version, tag=(i, j))
                 for i in cands for j in range(nc) for a in range(start, stop, piece)]
        out = {i: {"fail": np.zeros(m * nc, bool), "settle": np.zeros(m * nc), "peak": np.zeros(m * nc),
                   "cell": np.repeat(np.arange(nc), m)} for i in cands}
        for task, cols in self.backend.imap_unordered(compute_chunk, tasks):
            i, j = task.tag
            sl = slice(j * m + task.start - start, j * m + task.stop - start)
            o = out[i]
            o["fail"][sl] = cols["off_track"]
            o["settle"][sl] = cols["settle_time_s"]
            o["peak"][sl] = cols["off_track_peak_tracks"]
            if self.progress is not None:
                self.progress(task.stop - task.start)
        return out


def population_cells(cfg: Config) -> list[dict[str, Any]]:
    """The ``[population]`` overrides of the design population's cells: every gain
    point x temperature x friction level of ``[design_population]``, the configured
    ``[population]``'s friction range scaled by the level."""
    from ..design.population import DesignPopulation

    pop = DesignPopulation.from_config(cfg)
    flo, fhi = (float(x) for x in cfg.population.friction_level)
    return [{"gain_factor": [g, g], "temperature": t, "friction_level": [flo * f, fhi * f]}
            for g in pop.gain_factors for t in pop.temperatures for f in pop.friction_levels]


def _validation(o: Outcome, cells: list[dict[str, Any]] | None = None) -> dict[str, Any]:
    k, n = int(np.count_nonzero(o["fail"])), int(o["fail"].size)
    lo, hi = clopper_pearson(k, n)
    q = [_quantile(o["settle"], x) for x in (0.5, 0.99, 0.999)]
    fin = lambda x: x if math.isfinite(x) else None  # noqa: E731
    out: dict[str, Any] = {"failures": k, "seeks": n, "off_track_probability": k / n, "ci95": [lo, hi],
                           "settle_p50_s": fin(q[0]), "settle_p99_s": fin(q[1]), "settle_p99.9_s": fin(q[2])}
    if cells is not None and "cell" in o:
        per = []
        for j, c in enumerate(cells):
            sel = o["cell"] == j
            kj, nj = int(np.count_nonzero(o["fail"][sel])), int(np.count_nonzero(sel))
            per.append({"gain_factor": c["gain_factor"][0], "temperature": c["temperature"],
                        "friction_level": c["friction_level"], "failures": kj, "seeks": nj,
                        "ci95": list(clopper_pearson(kj, nj))})
        out["cells"] = per
        w = max(per, key=lambda c: c["failures"])
        out["worst_cell"] = w
    return out


@dataclass
class TuneResult:
    """Outcome of :func:`tune`: ``report`` is what ``DIR/tune.json`` holds."""

    best: Candidate
    reproduce: Candidate
    report: dict[str, Any]
    out: Path | None = None


def tune(
    cfg: Config,
    *,
    budget: int,
    seed: int = 0,
    out: str | Path | None = None,
    validation_seeks: int | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    backend: Backend | None = None,
    progress: bool = False,
    scheduler_timeout: float = DEFAULT_SCHEDULER_TIMEOUT,
) -> TuneResult:
    """Search the discontinuous term's parameters on the configured population.

    Parameters
    ----------
    cfg : Config
        ``[population]`` (the seeks), ``[tune]`` (ranges, candidates, eta, alpha),
        ``[vsm]`` (the reproduce settings, also a candidate).
    budget : int
        Total seeks, validation included.
    seed : int
    out : path, optional
        Directory for ``tune.json`` and ``tune.md``.
    validation_seeks : int, optional
        Fresh seeks for each validated setting (default ``budget // 5``; the search
        gets the rest).
    workers, scheduler, backend
        As for :func:`~vsme.campaign.runner.run_campaign`.
    progress : bool
        Progress bar on stderr (only when it is a terminal).
    scheduler_timeout : float
        Seconds to reach the scheduler (``--scheduler-timeout``).

    Returns
    -------
    TuneResult
    """

    budget = as_int(budget, "--budget", lo=1, hi=MAX_TUNE_BUDGET)
    seed = as_int(seed, "--seed", lo=0, hi=2**63 - 1)
    if cfg.population.estimator != "vsme":
        raise ConfigError("population.estimator", "tune searches the VSME's discontinuous term; the conventional "
                                                  "estimator has none (set estimator = \"vsme\")")
    if cfg.tune.integral_hz is not None and cfg.estimator.poles is not None:
        raise ConfigError("tune.integral_hz", "cannot search the integral pole when [estimator] poles is given")
    v = budget // 5 if validation_seeks is None else as_int(validation_seeks, "--validation-seeks", lo=1,
                                                            hi=MAX_TUNE_BUDGET)
    search = budget - 2 * v
    ncand = int(cfg.tune.candidates) + 1
    ncell = len(population_cells(cfg))
    if v < ncell or search < 2 * ncand * ncell:
        if validation_seeks is None:  # v = budget // 5: smallest budget with budget - 2 (budget // 5) >= 2 ncand
            need = next(b for b in range(2 * ncand * ncell, 10 * ncand * ncell + 10 * ncell)
                        if b // 5 >= ncell and b - 2 * (b // 5) >= 2 * ncand * ncell)
        else:
            need = 2 * ncand * ncell + 2 * max(v, ncell)
        raise ParameterError(
            "--budget",
            f"too small: {budget} seeks leave {search} for the search of {ncand} candidates on {ncell} cells of "
            f"[design_population] after 2 x {v} validation seeks; need at least {need}",
        )
    if out is not None:
        output_dir(out, "--out")  # before the search, not after it
    base = reproduce_candidate(cfg)
    cands = [base] + latin_candidates(cfg, int(cfg.tune.candidates), seed)
    if cfg.tune.integral_hz is None:
        cands[0] = Candidate(base.gamma, base.delta_tracks, base.lowpass_hz, None, "reproduce")
    own = backend is None
    t0 = time.perf_counter()
    bk = make_backend(workers, scheduler, scheduler_timeout) if backend is None else backend
    bar = Progress("tune", total=search + 2 * v, unit="seek", quiet=not progress)  # a bar, or lines in a log
    try:
        # every candidate's system is designed on every cell before the first seek: say so
        bar.stage(f"designing {len(cands)} candidates on {ncell} cells")
        obj = DriveObjective(cfg, cands, seed, bk, progress=bar.update)
        bar.stage("seeks")
        quantile = float(cfg.design_population.quantile)
        hv = successive_halving(len(cands), obj, search, eta=int(cfg.tune.eta), alpha=float(cfg.tune.alpha),
                                quantile=quantile, cost=ncell)
        best = hv.best
        vid = v // ncell  # seek ids per cell of the validation
        bar.set_total(hv.seeks_used + 2 * vid * ncell)
        val_ids = [0] if best == 0 else [best, 0]
        vres = obj(val_ids, VALIDATION_OFFSET, VALIDATION_OFFSET + vid)
    finally:
        bar.close()
        if own:
            bk.close()
    wall = time.perf_counter() - t0
    vb, vr = vres[best], vres[0]
    report = {
        "seed": seed,
        "budget": budget,
        "search_budget": search,
        "search_seeks": hv.seeks_used,
        "validation_seeks": vid * ncell,
        "validation_ids": [VALIDATION_OFFSET, VALIDATION_OFFSET + vid],
        "method": {"name": "successive halving with common random numbers", "eta": int(cfg.tune.eta),
                   "alpha": float(cfg.tune.alpha), "candidates": len(cands), "design": "Latin hypercube in log space",
                   "objective": (f"failures in the worst cell of [design_population] ({ncell} cells)" if quantile >= 1.0
                                 else f"the {quantile:g} quantile of the failures over the {ncell} cells of "
                                      "[design_population]") + ", ties by the failures over all cells, the "
                                 "settle-time p99, then the median off-track peak",
                   "quantile": quantile},
        "population": dict(cfg.population),
        "cells": obj.cells,
        "ranges": {k: cfg.tune[k] for k in ("gamma", "delta_tracks", "lowpass_hz", "integral_hz")},
        "candidates": [c.as_dict() for c in cands],
        "rungs": hv.rungs,
        "best": {**cands[best].as_dict(), "index": best, "validation": _validation(vb, obj.cells)},
        "reproduce": {**cands[0].as_dict(), "index": 0, "validation": _validation(vr, obj.cells)},
        "paired": {"p_best_worse_than_reproduce": paired_worse_pvalue(vb["fail"], vr["fail"]),
                   "p_reproduce_worse_than_best": paired_worse_pvalue(vr["fail"], vb["fail"])},
        "wall_s": wall,
        "seeks_per_s": (hv.seeks_used + vid * ncell * len(val_ids)) / wall if wall > 0 else None,
    }
    res = TuneResult(best=cands[best], reproduce=cands[0], report=report)
    if out is not None:
        res.out = Path(out)
        res.out.mkdir(parents=True, exist_ok=True)
        atomic_write_json(res.out / "tune.json", report)
        atomic_write_bytes(res.out / "tune.md", render_report(report).encode())
    return res


def _fmt_p(x: float) -> str:
    return f"{100 * x:.3g} %"


def _fmt_ms(x: float | None) -> str:
    return "not settled" if x is None else f"{1e3 * x:.3f} ms"


def render_report(r: dict[str, Any]) -> str:
    """The side-by-side Markdown report of a :func:`tune` result."""
    b, p = r["best"], r["reproduce"]
    rows = [("gamma", f"{b['gamma']:.4g}", f"{p['gamma']:.4g}"),
            ("delta (tracks)", f"{b['delta_tracks']:.4g}", f"{p['delta_tracks']:.4g}"),
            ("low-pass (Hz)", f"{b['lowpass_hz']:.4g}", f"{p['lowpass_hz']:.4g}")]
    if b["integral_hz"] is not None or p["integral_hz"] is not None:
        fmt = lambda x: "as designed" if x is None else f"{x:.4g}"  # noqa: E731
        rows.append(("integral pole (Hz)", fmt(b["integral_hz"]), fmt(p["integral_hz"])))
    vb, vp = b["validation"], p["validation"]
    rows += [
        ("off-track (validation)", f"{vb['failures']}/{vb['seeks']} = {_fmt_p(vb['off_track_probability'])}",
         f"{vp['failures']}/{vp['seeks']} = {_fmt_p(vp['off_track_probability'])}"),
        ("95 % interval", f"[{_fmt_p(vb['ci95'][0])}, {_fmt_p(vb['ci95'][1])}]",
         f"[{_fmt_p(vp['ci95'][0])}, {_fmt_p(vp['ci95'][1])}]"),
        ("settle p50", _fmt_ms(vb["settle_p50_s"]), _fmt_ms(vp["settle_p50_s"])),
        ("settle p99", _fmt_ms(vb["settle_p99_s"]), _fmt_ms(vp["settle_p99_s"])),
    ]
    if "worst_cell" in vb and "worst_cell" in vp:
        wc = lambda c: (f"{c['failures']}/{c['seeks']} (gain {c['gain_factor']:g}, {c['temperature']})")  # noqa: E731
        rows.append(("worst cell (validation)", wc(vb["worst_cell"]), wc(vp["worst_cell"])))
    head = ("", f"tuned ({b['label']})", "reproduce")
    w0, w1, w2 = (max(len(x[j]) for x in rows + [head]) for j in range(3))
    lines = [
        f"# vsme tune (seed {r['seed']})",
        "",
        f"Successive halving (eta {r['method']['eta']}) over {r['method']['candidates']} candidates with common random "
        f"numbers, judged by {r['method']['objective'].split(', ties')[0]}: {r['search_seeks']} of "
        f"{r.get('search_budget', r['search_seeks'])} search seeks used"
        + (
            " (stopped early: one candidate was significantly better than all others)"
            if r["search_seeks"] < r.get("search_budget", 0) * 0.9
            else ""
        )
        + f", then {r['validation_seeks']} fresh seeks per setting (ids from {r['validation_ids'][0]}).",
        "",
        f"| {head[0]:{w0}} | {head[1]:{w1}} | {head[2]:{w2}} |",
        f"|{'-' * (w0 + 2)}|{'-' * (w1 + 2)}|{'-' * (w2 + 2)}|",
    ]
    lines += [f"| {a:{w0}} | {x:{w1}} | {y:{w2}} |" for a, x, y in rows]
    pr = r["paired"]
    lines += [
        "",
        f"Paired exact test on the validation seeks: p(tuned worse) = {pr['p_best_worse_than_reproduce']:.3g}, "
        f"p(reproduce worse) = {pr['p_reproduce_worse_than_best']:.3g}.",
        "",
    ]
    return "\n".join(lines)
