"""Random-distance seeks under the pivot nonlinearity, paper Sec. 3.2, Figs. 11-12.

Seek sets. A set is a range of seek ids of the paper's population
(:func:`paper_population`: distances uniform over the stroke in whole tracks, random
direction; :class:`~vsme.simulate.population.Population`, the same one campaigns
draw from). A seek's distance (and noise) depends only on ``(seed, seek id)``, never
on the batch. Every seek starts from rest with the friction relaxed (the engine
simulates seeks independently; the paper's drive carried its pivot history from seek
to seek).

Failure (off-track, paper Sec. 3.2): the engine's ``off_track`` flag on the true head
position with the ``[seek]`` window ``off_track_window_tracks`` (0.025: 2.5 % of a
track pitch); :func:`vsme.experiments.context.failure_criterion` describes the test
the engine applies. Diverged seeks count as failures. Its probability has a
Clopper-Pearson interval (:mod:`vsme.stats`).

Window curve: for other half-widths ``w`` the probability that the engine's
``off_track_peak_tracks`` (the peak error over a fixed interval after the reference,
``failure_criterion(...)["peak_interval_s"]``) exceeds ``w``: a fixed-interval version
of the test, to show how the outcome depends on the width of the window.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..simulate.population import Population
from ..simulate.seeks import SeekSpec, simulate_seeks
from ..simulate.status import STATUS_DIVERGED, count_status
from ..simulate.system import SeekSystem
from ..stats import Proportion, finite_median, finite_percentile, intervals_separated, json_float, proportion
from .context import Context, failure_criterion

__all__ = ["paper_population", "run_set", "n_chunks", "summarize", "window_curve", "WINDOWS_TRACKS"]

Array = NDArray[np.float64]

#: Off-track windows (tracks, half-width) of the sensitivity curve.
WINDOWS_TRACKS = (0.025, 0.05, 0.075, 0.1, 0.15, 0.2, 0.3, 0.5)

_CHUNK = 500


def paper_population(ctx: Context, distance: str = "uniform") -> Population:
    """The paper's random seeks (Sec. 3.2): whole-track distances uniform on
    ``[1, stroke]``, random direction, nominal VCM gain and noise (the temperature is
    set per run through the friction scale). ``distance = "log_uniform"``: the same
    with distances log-uniform over the stroke (every decade equally often)."""
    return Population(distance=distance, distance_min=1.0, distance_max=float(ctx.drive.stroke_tracks),
                      whole_tracks=True, direction="random", gain_factor=(1.0, 1.0), temperature="normal",
                      special_scale=ctx.special_scale, special_fraction=0.0, friction_level=(1.0, 1.0),
                      disturbance_level=(1.0, 1.0), estimator="vsme", law="eq42")


def run_set(
    ctx: Context,
    first_id: int,
    n: int,
    system: SeekSystem,
    *,
    friction_scale: float,
    record: int = 0,
    population: Population | None = None,
) -> tuple[dict[str, Array], dict[int, dict[str, Array]]]:
    """Simulate one seek set in chunks (progress one step per chunk).

    Parameters
    ----------
    ctx : Context
    first_id, n : int
        The set's ids.
    system : SeekSystem
        The controller (:meth:`Context.controller`) on the drive.
    friction_scale : float
        Pivot friction relative to normal temperature (>= 0).
    record : int
        Keep the trajectories of the first ``record`` seeks.
    population : Population, optional
        The seeks' distribution; default :func:`paper_population`.

    Returns
    -------
    metrics : dict of ndarray
        The engine's metrics for all ``n`` seeks, plus ``distance_tracks``.
    trajectories : dict
        ``{i: channels}`` of the recorded seeks (``i`` = position in the set).
    """
    pop = paper_population(ctx) if population is None else population
    parts: list[dict[str, Array]] = []
    dists: list[Array] = []
    traj: dict[int, dict[str, Array]] = {}
    for a in range(0, n, _CHUNK):
        b = min(n, a + _CHUNK)
        p = pop.draw(ctx.seed, first_id + a, first_id + b)
        spec = SeekSpec(p["distance_tracks"], 1.0, friction_scale, 1.0, p["seek_id"])
        rec = [i - a for i in range(a, min(b, record))]
        out = simulate_seeks(spec, system, seed=ctx.seed, record=rec)
        parts.append(out.metrics)
        dists.append(p["distance_tracks"])
        for i in rec:
            traj[a + i] = out.trajectories[i]
        ctx.progress.step()
    metrics = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    metrics["distance_tracks"] = np.concatenate(dists)
    return metrics, traj


def n_chunks(n: int) -> int:
    """Progress steps of :func:`run_set` for ``n`` seeks."""
    return -(-n // _CHUNK)


def window_curve(metrics: dict[str, Array], windows: tuple[float, ...] = WINDOWS_TRACKS) -> list[float]:
    """Failure probability for other off-track half-widths (tracks), from the peak error
    in the off-track test interval (diverged seeks fail at every width)."""
    pk = np.where(metrics["status"] == STATUS_DIVERGED, np.inf, metrics["off_track_peak_tracks"])
    return [float(np.mean(pk > w)) for w in windows]


def summarize(metrics: dict[str, Array]) -> dict[str, Any]:
    """Off-track probability with its 95 % interval, settle-time statistics and status counts
    (``status_counts``: seeks of each :class:`~vsme.simulate.status.SeekStatus`, by name).

    Settle times: ``settle_s`` from the start of the seek (the engine's
    ``settle_time_s``), ``settle_after_reference_s`` from the end of the reference;
    ``inf`` (never settled) counts in the medians, which are None when more than half
    never settled.
    """
    pr = proportion(metrics["off_track"])
    st = metrics["settle_time_s"]
    after = st - metrics["seek_time_s"]
    pk = metrics["off_track_peak_tracks"]
    return {
        "n": pr.n,
        "failures": pr.k,
        "off_track_probability": pr.p,
        "ci95": list(pr.ci95),
        "settle_s_median": json_float(finite_median(st)),
        "settle_after_reference_s_median": json_float(finite_median(after)),
        "settle_after_reference_s_p90": json_float(finite_percentile(after, 90)),
        "never_settled_fraction": float(np.mean(~np.isfinite(st))),
        "fine_settle_available": "fine_settle_time_s" in metrics,
        "fine_settle_after_reference_s_median": (
            json_float(finite_median(metrics["fine_settle_time_s"] - metrics["seek_time_s"]))
            if "fine_settle_time_s" in metrics
            else None
        ),
        "off_track_peak_tracks_median": float(np.median(pk)),
        "off_track_peak_tracks_mean": float(np.mean(pk[np.isfinite(pk)])) if np.any(np.isfinite(pk)) else None,
        "status_counts": count_status(metrics["status"], "status"),
        "window_curve": window_curve(metrics),
    }


#: Conditions of the random-seek experiment: name -> friction scale (None: the special scale).
CONDITIONS: dict[str, float | None] = {"special": None, "normal": 1.0, "no_friction": 0.0}


def random_steps(ctx: Context) -> int:
    """Progress steps of :func:`run_random`."""
    return 2 * len(CONDITIONS) * n_chunks(ctx.sizes.random_seeks)


def run_random(ctx: Context) -> tuple[dict[str, Any], dict[str, Any]]:
    """Figs. 11-12 on the evaluation set: conventional against VSME (Eq. 42 law).

    The main condition is the special temperature (friction x ``special_scale``); the
    same seeks (same distances and noise) are also run at normal temperature and
    without friction, to show what the drive model gives without the nonlinearity.

    Returns
    -------
    results : dict
        ``n``, ``conventional`` and ``vsme`` summaries (:func:`summarize`) at the special
        temperature, ``intervals_separated``, ``conditions`` (all three), the set, the
        law parameters and the criterion.
    traces : dict
        ``strip[controller]``: recorded trajectories and metrics of the first
        ``strip_seeks`` seeks; ``settle_after_reference_s[controller]``: all values;
        ``windows_tracks`` and the curves, for the figures.
    """
    rp = ctx.cfg.reproduce
    n = ctx.sizes.random_seeks
    first = rp.evaluation_first_id
    res: dict[str, Any] = {"n": n, "set": {"first_id": first, "last_id": first + n - 1, "n": n},
                           "population": paper_population(ctx).describe(),
                           "special_scale": ctx.special_scale, "stroke_tracks": ctx.drive.stroke_tracks,
                           "law": {"name": "eq42", "gamma": ctx.cfg.vsm.gamma, "delta_tracks": ctx.cfg.vsm.delta,
                                   "lowpass_hz": ctx.cfg.vsm.lowpass_hz},
                           "criterion": failure_criterion(ctx.settings),
                           # the settle times' resolution: a seek settles at a control update
                           "update_s": float(ctx.design.model.Tm),
                           "windows_tracks": list(WINDOWS_TRACKS), "conditions": {}}
    traces: dict[str, Any] = {"strip": {}, "settle_after_reference_s": {}, "windows_tracks": list(WINDOWS_TRACKS),
                              "curves": {}}
    for cond, scale in CONDITIONS.items():
        sc = ctx.special_scale if scale is None else scale
        res["conditions"][cond] = {"friction_scale": sc}
        for est, law in (("conventional", "none"), ("vsme", "eq42")):
            ctx.progress.stage(f"random seeks: {cond}, {est}")
            rec = min(rp.strip_seeks, n) if cond == "special" else 0
            m, traj = run_set(ctx, first, n, ctx.controller(est, law), friction_scale=sc, record=rec)
            summ = summarize(m)
            res["conditions"][cond][est] = summ
            traces["curves"][f"{cond}/{est}"] = summ["window_curve"]
            if cond == "special":
                res[est] = summ
                traces["settle_after_reference_s"][est] = m["settle_time_s"] - m["seek_time_s"]
                traces["strip"][est] = {"trajectories": [traj[i] for i in range(rec)],
                                        "distance_tracks": m["distance_tracks"][:rec],
                                        "settle_time_s": m["settle_time_s"][:rec],
                                        "seek_time_s": m["seek_time_s"][:rec], "off_track": m["off_track"][:rec]}

    def prop(s: dict[str, Any]) -> Proportion:
        return Proportion(k=s["failures"], n=s["n"], p=s["off_track_probability"], ci95=tuple(s["ci95"]))

    res["intervals_separated"] = intervals_separated(prop(res["conventional"]), prop(res["vsme"]))
    return res, traces
