"""The campaign stage of ``vsme bench``: a campaign of the bench workload against its engine.

The workload is the bench's seek (8 tracks on the default drive at its normal temperature)
as a campaign population (:data:`BENCH_POPULATION`: ``distance_min_tracks =
distance_max_tracks = 8``, forward, normal temperature), each seek simulated for its
reference and ``[seek] post_seek_s`` as every campaign's seeks are. What is measured:

* ``engine_seeks_per_s``: one lane engine on one numba thread running the same seeks (the
  first :data:`ENGINE_SEEKS` of the campaign, drawn as the campaign draws them), the
  engine alone (:func:`~vsme.simulate.seeks.simulate_seeks` on the population's seek
  batch), best of the repeats, in this process before and after the campaigns;
* ``campaign_seeks_per_s``: a campaign of ``seeks`` seeks on ``workers`` local workers,
  its chunks on disk, run by :func:`~vsme.campaign.runner.run_campaign` (what ``vsme
  campaign`` runs) in a fresh Python process: the seeks over the wall time of its
  computation (from the workers' start to the last chunk and the manifest on disk:
  worker start-up, the population draws, chunk hand-over, Parquet writing, checksums
  and progress included; the summary written after it is reported apart as
  ``summary_s``);
* ``campaign_efficiency`` = ``campaign_seeks_per_s / (workers * engine_seeks_per_s)``,
  and the same ratio in CPU time (``campaign_cpu_efficiency``: the engine's CPU seconds
  for the campaign's seeks over the CPU seconds of the campaign's process tree until its
  last chunk, which time lost to other work on a shared machine does not change);
* the efficiency's two factors: ``engines_side_by_side_seeks_per_s``, ``workers`` lane
  engines run at once on as many threads of this process (each its own seeks of the
  campaign, one numba thread each), without the campaign path, best of the repeats;
  ``engines_scaling`` = that over ``workers`` times one engine (what the machine gives
  ``workers`` busy cores: shared caches, clocks, a virtual machine's neighbours) and
  ``campaign_path_efficiency`` = the campaign over the engines side by side (what the
  chunks, Parquet, checksums and progress leave), whose product is
  ``campaign_efficiency``;
* the start-up apart: ``campaign_first_chunk_s``, the first chunk on disk after the call
  (the workers starting, numba's first use in the process and the kernels loading from
  its cache, one chunk); ``campaign_steady_seeks_per_s``, the seeks of the chunks that
  land after the first ``workers`` over the time from the ``workers``-th chunk on disk to
  the last, and ``campaign_steady_path_efficiency``, that over the engines side by side
  (what the path costs once started; ``None`` with fewer than ``workers + 1`` chunks);
  ``campaign_kernels_compiled``, the kernel signatures the campaigns compiled instead of
  loading from numba's cache (:func:`kernels_compiled`; not 0 means the timed window
  held the compiler); ``campaign_engine_load_s``, the engine's one-time load in a fresh
  process (:func:`engine_load_child`: numba's set-up and the kernels from its cache, best
  of the repeats, each in its own process; every load is in ``campaign_engine_loads``),
  and ``campaign_engine_load_share``, that over the campaign's timed window (the
  campaign's first kernel call pays it once, its other workers waiting on numba's lock);
  ``campaign_engine_load_kernels_compiled``, the kernels those processes compiled (not 0:
  the load timed the compiler);
* memory: the same campaign at a quarter of the seeks first, each in its own process,
  so each peak is its own: the peak resident set of the campaign's process (its local
  workers are its threads; ``VmHWM`` where ``/proc`` has it) and of the largest process
  it started, if any (``getrusage``). ``campaign_peak_rss_mb`` is the larger at ``seeks``, and
  ``campaign_rss_growth_mb`` what it gained over the quarter-size campaign;
* every campaign is verified (:func:`~vsme.campaign.verify.verify_campaign`, what
  ``vsme campaign --verify`` runs) and then removed by :func:`remove_campaign`: only the
  files it wrote, then its directories if they are empty; anything else is left and
  named.
"""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from .._errors import ParameterError, SimulationError
from .._validate import as_int

__all__ = ["campaign_bench", "remove_campaign", "bench_config", "check_campaign_seeks", "run_child", "kernels_compiled",
           "engine_load_child",
           "BENCH_POPULATION", "DEFAULT_CAMPAIGN_SEEKS", "MIN_CAMPAIGN_SEEKS", "MAX_CAMPAIGN_SEEKS",
           "CAMPAIGN_WORKERS", "EFFICIENCY_TARGET", "ENGINE_SEEKS", "LOAD_SEEKS"]

#: The bench's seek as a ``[population]``: 8 tracks forward at the normal temperature.
BENCH_POPULATION: dict[str, Any] = {"distance_min_tracks": 8.0, "distance_max_tracks": 8.0, "direction": "forward",
                                    "temperature": "normal"}
#: Seeks of the bench's campaign (``--campaign-seeks``).
DEFAULT_CAMPAIGN_SEEKS = 10**6
#: Fewest ``--campaign-seeks`` (0 skips the stage): the memory check runs a quarter of them.
MIN_CAMPAIGN_SEEKS = 1000
#: Most ``--campaign-seeks`` (about 0.04 KB of Parquet per seek on disk while it runs).
MAX_CAMPAIGN_SEEKS = 10**7
#: Local workers of the bench's campaign.
CAMPAIGN_WORKERS = 2
#: The least ``campaign_efficiency`` (the campaign path costs at most 15 % of the engines' time).
EFFICIENCY_TARGET = 0.85
#: Seeks of the engine's own timing.
ENGINE_SEEKS = 20_000
#: Seeks of each call that times the engine's one-time load (:func:`engine_load_child`).
LOAD_SEEKS = 64
_SEED = 1


def bench_config() -> Any:
    """The validated configuration of the bench's campaign (the preset with :data:`BENCH_POPULATION`)."""
    from ..config.loader import parse_config

    return parse_config({"population": dict(BENCH_POPULATION)})


def check_campaign_seeks(seeks: Any) -> int:
    """``--campaign-seeks``: 0 (no campaign stage) or :data:`MIN_CAMPAIGN_SEEKS` .. :data:`MAX_CAMPAIGN_SEEKS`."""
    n = as_int(seeks, "--campaign-seeks", lo=0, hi=MAX_CAMPAIGN_SEEKS)
    if 0 < n < MIN_CAMPAIGN_SEEKS:
        raise ParameterError("--campaign-seeks", f"must be 0 (no campaign) or at least {MIN_CAMPAIGN_SEEKS} (the "
                                                 f"memory check runs a quarter of them), got {n}")
    return n


def _maxrss_mb(who: int) -> float:
    """Peak resident set (MB) of ``resource.RUSAGE_SELF`` or ``RUSAGE_CHILDREN`` (KiB on Linux, bytes on macOS)."""
    raw = resource.getrusage(who).ru_maxrss
    return raw / (2**20 if sys.platform == "darwin" else 2**10)


def _own_peak_rss_mb() -> float:
    """Peak resident set (MB) of this process's own memory: ``VmHWM`` where ``/proc`` has it
    (Linux keeps the ``ru_maxrss`` of the process that started this one across ``exec``, so
    a process started by a large one would report that one's peak), else ``ru_maxrss``."""
    try:
        with open("/proc/self/status", encoding="ascii", errors="replace") as fh:
            for line in fh:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 2**10
    except (OSError, ValueError, IndexError):
        pass
    return _maxrss_mb(resource.RUSAGE_SELF)


def _cpu_s(who: int) -> float:
    ru = resource.getrusage(who)
    return ru.ru_utime + ru.ru_stime


def kernels_compiled() -> int:
    """Signatures the engines' kernels compiled in this process instead of loading them from
    numba's cache (``Dispatcher.stats.cache_misses`` of the engine modules loaded so far): a
    campaign that compiles inside its timed window is timing the compiler, not the campaign."""
    import numba

    n = 0
    for name in ("vsme.simulate.lanes", "vsme.simulate.kernel"):
        mod = sys.modules.get(name)
        for obj in vars(mod).values() if mod is not None else ():
            if isinstance(obj, numba.core.dispatcher.Dispatcher):
                n += sum(obj.stats.cache_misses.values())
    return n


def run_child(seeks: int, workers: int, out: str) -> dict[str, Any]:
    """The campaign of the bench in this (fresh) process; returns what :func:`campaign_bench` reports of it."""
    from .runner import run_campaign

    cfg = bench_config()
    marks: list[float] = []
    landed: list[tuple[float, int]] = []  # (s since the call, seeks) of each chunk as it lands on disk

    def on_chunk(a: int, b: int) -> None:
        marks.append(_cpu_s(resource.RUSAGE_SELF))
        landed.append((time.perf_counter() - t0, b - a))

    cpu0 = _cpu_s(resource.RUSAGE_SELF)
    t0 = time.perf_counter()
    res = run_campaign(cfg, seeks=seeks, seed=_SEED, out=out, workers=workers, on_chunk=on_chunk)
    total = time.perf_counter() - t0
    session = res.summary["throughput"]["last_session"]
    # the steady state: the chunks that land after each worker's first, over the time from the
    # workers-th chunk on disk to the last (the start-up, kernels loading included, left out)
    steady = None
    if len(landed) > workers and landed[-1][0] > landed[workers - 1][0]:
        steady = sum(n for _t, n in landed[workers:]) / (landed[-1][0] - landed[workers - 1][0])
    return {
        "seeks": seeks, "workers": workers, "chunk_size": res.chunk_size, "chunks": res.chunks_computed,
        "backend": session.get("backend"),
        "compute_s": float(session["wall_s"]), "seeks_per_s": float(session["seeks_per_s"]),
        "first_chunk_s": landed[0][0] if landed else None, "steady_seeks_per_s": steady,
        "kernels_compiled": kernels_compiled(),
        "total_s": total, "summary_s": total - float(session["wall_s"]),
        "cpu_s": (marks[-1] if marks else _cpu_s(resource.RUSAGE_SELF)) - cpu0 + _cpu_s(resource.RUSAGE_CHILDREN),
        "peak_rss_parent_mb": _own_peak_rss_mb(),
        # processes it started and reaped (none with the local backends, whose workers are threads)
        "peak_rss_worker_mb": _maxrss_mb(resource.RUSAGE_CHILDREN) or None,
    }


def engine_load_child(seeks: int = LOAD_SEEKS) -> dict[str, Any]:
    """The engine's one-time load in this (fresh) process, as a campaign worker meets it.

    The bench's system is built first (as :func:`~vsme.campaign.runner.run_campaign`
    builds it before its timed window); then the worker's own call
    (:meth:`~vsme.campaign.worker.CampaignSystem.simulate`, one numba thread) runs the
    campaign's first ``seeks`` seeks twice. The first call pays numba's set-up in the
    process (its lazy imports and registries) and the kernels' loading from its cache;
    ``load_s`` is that call's wall time less the second's.
    """
    import numba

    from .worker import CampaignSystem

    ctx = CampaignSystem.build(bench_config())
    numba.set_num_threads(1)
    walls = []
    for _ in range(2):
        t0 = time.perf_counter()
        ctx.simulate(_SEED, 0, seeks)
        walls.append(time.perf_counter() - t0)
    return {"seeks": seeks, "first_s": walls[0], "warm_s": walls[1], "load_s": walls[0] - walls[1],
            "kernels_compiled": kernels_compiled()}


def _child_main(argv: list[str]) -> int:
    """``python -c`` entry of the bench's children; prints one JSON object. ``SEEKS WORKERS
    OUT``: :func:`run_child`; ``load``: :func:`engine_load_child`."""
    if argv[:1] == ["load"]:
        res = engine_load_child()
    else:
        seeks, workers, out = int(argv[0]), int(argv[1]), argv[2]
        res = run_child(seeks, workers, out)
    sys.stdout.write(json.dumps(res) + "\n")
    return 0


def _run_in_child(args: list[str], what: str) -> dict[str, Any]:
    """:func:`_child_main` with ``args`` in a fresh Python process on the lane engine;
    ``what`` names it in the error of a child that fails."""
    code = "import sys; from vsme.campaign.bench import _child_main; raise SystemExit(_child_main(sys.argv[1:]))"
    p = subprocess.run([sys.executable, "-c", code, *args], capture_output=True,
                       text=True, env=dict(os.environ, VSME_ENGINE="lanes"), check=False)
    if p.returncode != 0:
        last = (p.stderr.strip().splitlines() or ["no message"])[-1]
        raise SimulationError(f"the bench's {what} failed ({last})")
    out_json: dict[str, Any] = json.loads(p.stdout.strip().splitlines()[-1])
    return out_json


def remove_campaign(out: Path) -> list[Path]:
    """Remove the campaign in ``out``: the files it wrote (its manifest, the chunks the
    manifest lists, its summary and figures, its lock), then ``out/chunks`` and ``out``
    when they are empty. Returns what was left (files vsme did not write, named by
    :func:`~vsme.campaign.store.survey`), untouched."""
    from . import store
    from .lock import LOCK_FILE

    manifest = store.read_manifest(out)
    foreign = store.survey(out).foreign
    if manifest is not None:
        for name in manifest.get("chunks", []):
            (out / store.CHUNK_DIR / name).unlink(missing_ok=True)
    summary = out / "summary.json"
    if summary.is_file():
        try:
            figures = json.loads(summary.read_text(encoding="utf-8")).get("figures", [])
        except (OSError, ValueError):
            figures = []
        for fg in figures:
            if isinstance(fg, dict) and isinstance(fg.get("file"), str) and "/" not in fg["file"]:
                (out / fg["file"]).unlink(missing_ok=True)
    for name in ("summary.json", "summary.html", LOCK_FILE, store.MANIFEST):
        (out / name).unlink(missing_ok=True)
    for d in (out / store.CHUNK_DIR, out):
        try:
            d.rmdir()
        except OSError:
            break  # not empty: what is left is not the campaign's
    return foreign


def _engine_rate(ctx: Any, seeks: int) -> tuple[float, float]:
    """(wall s, CPU s) of one lane engine on one numba thread for the campaign's first ``seeks`` seeks."""
    import numba

    from ..simulate.seeks import simulate_seeks

    spec = ctx.population.spec(ctx.population.draw(_SEED, 0, seeks))
    old = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        t0, c0 = time.perf_counter(), time.process_time()
        simulate_seeks(spec, ctx.system, seed=_SEED, engine="lanes")
        return time.perf_counter() - t0, time.process_time() - c0
    finally:
        numba.set_num_threads(old)


def _engines_side_by_side(ctx: Any, seeks: int, workers: int) -> float | None:
    """Wall s of ``workers`` lane engines run at once on as many threads of this process,
    each on one numba thread, each its own ``seeks`` of the campaign's first seeks: the
    campaign's ceiling on this machine, without its path. ``None`` when numba's threading
    layer does not run kernels of several threads at once (the campaign's threads then
    take turns, :func:`~vsme.campaign.worker.kernels_concurrent`)."""
    import threading

    import numba

    from ..simulate.seeks import simulate_seeks
    from .worker import kernels_concurrent

    if not kernels_concurrent():
        return None
    specs = [ctx.population.spec(ctx.population.draw(_SEED, k * seeks, (k + 1) * seeks)) for k in range(workers)]
    failed: list[BaseException] = []

    def run(spec: Any) -> None:
        try:
            numba.set_num_threads(1)  # this thread's own setting
            simulate_seeks(spec, ctx.system, seed=_SEED, engine="lanes")
        except BaseException as exc:  # noqa: BLE001 - re-raised in the caller's thread
            failed.append(exc)

    threads = [threading.Thread(target=run, args=(sp,)) for sp in specs]
    t0 = time.perf_counter()
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    wall = time.perf_counter() - t0
    if failed:
        raise failed[0]
    return wall


def _silent(stage: str) -> None:
    """The default progress callback: says nothing."""


def campaign_bench(seeks: int = DEFAULT_CAMPAIGN_SEEKS, workers: int = CAMPAIGN_WORKERS, repeats: int = 3,
                   root: str | Path | None = None, progress: Callable[[str], None] = _silent) -> dict[str, Any]:
    """Time a campaign of the bench workload against one engine (see the module's text).

    Parameters
    ----------
    seeks : int
        Seeks of the campaign (``--campaign-seeks``, :func:`check_campaign_seeks`); a
        campaign of ``seeks // 4`` runs first for the memory check.
    workers : int
        Local workers (>= 1).
    repeats : int
        Timed runs of the engine before the campaigns and again after (best kept).
    root : path, optional
        Where the temporary directory of the campaigns is made (default: the system's).
    progress : callable
        Called with the name of each stage as it starts.

    Returns
    -------
    dict
        The ``campaign_*`` figures of ``vsme bench --json``.
    """
    from .verify import verify_campaign
    from .worker import CampaignSystem

    seeks = check_campaign_seeks(seeks)
    if seeks == 0:
        raise ParameterError("--campaign-seeks", "0 means no campaign stage: do not call campaign_bench")
    workers = as_int(workers, "workers", lo=1)
    repeats = as_int(repeats, "--repeats", lo=1)
    ctx = CampaignSystem.build(bench_config())
    n_eng = min(ENGINE_SEEKS, seeks)
    progress(f"campaign stage: one engine on one thread, {n_eng} of the campaign's seeks")
    _engine_rate(ctx, min(64, n_eng))  # compile or load the kernels
    timings = [_engine_rate(ctx, n_eng) for _ in range(repeats)]
    progress(f"campaign stage: {workers} engines side by side on {workers} threads, {n_eng} seeks each")
    pairs = [_engines_side_by_side(ctx, n_eng, workers) for _ in range(repeats)]
    tmp = Path(tempfile.mkdtemp(prefix="vsme-bench-campaign-", dir=None if root is None else str(root)))
    runs: dict[str, dict[str, Any]] = {}
    left: list[str] = []
    try:
        for label, n in (("quarter", seeks // 4), ("full", seeks)):
            out = tmp / f"campaign-{n}"
            progress(f"campaign stage: {n} seeks on {workers} workers, chunks on disk")
            run = _run_in_child([str(n), str(workers), str(out)], f"campaign of {n} seeks")
            progress(f"campaign stage: verifying the campaign of {n} seeks, then removing it")
            v = verify_campaign(out)
            run["verified"] = v.ok
            run["verification"] = v.describe()
            left += [str(p.relative_to(tmp)) for p in remove_campaign(out)]
            runs[label] = run
    finally:
        try:
            tmp.rmdir()
        except OSError:
            left.append(".")
    progress(f"campaign stage: the engine's one-time load in a fresh process, {repeats} time(s)")
    loads = [_run_in_child(["load"], "engine's load") for _ in range(repeats)]
    progress("campaign stage: the engine again")
    timings += [_engine_rate(ctx, n_eng) for _ in range(repeats)]
    pairs += [_engines_side_by_side(ctx, n_eng, workers) for _ in range(repeats)]
    eng_wall = min(t[0] for t in timings) / n_eng
    eng_cpu = min(t[1] for t in timings) / n_eng
    full, quarter = runs["full"], runs["quarter"]

    def peak(run: dict[str, Any]) -> float:
        return float(max(run["peak_rss_parent_mb"], run["peak_rss_worker_mb"] or 0.0))

    rate = full["seeks_per_s"]
    load = min(float(r["load_s"]) for r in loads)
    eff = rate / (workers * (1.0 / eng_wall))
    side = None if any(w is None for w in pairs) else workers * n_eng / min(w for w in pairs if w is not None)
    return {
        "campaign_workload": {
            "population": dict(BENCH_POPULATION), "seed": _SEED, "seeks": seeks, "workers": workers,
            "chunk_size": full["chunk_size"],
            "steps_per_seek": int(ctx.system.updates_per_seek(float(BENCH_POPULATION["distance_max_tracks"]))),
        },
        "engine_seeks_per_s": 1.0 / eng_wall,
        "engine_cpu_s_per_seek": eng_cpu,
        "engine_timings_s": [list(t) for t in timings],
        "engine_timed_seeks": n_eng,
        "campaign_seeks_per_s": rate,
        "campaign_efficiency": eff,
        # the efficiency's two factors: the machine's (engines side by side against one alone)
        # and the campaign path's (the campaign against the engines side by side)
        "engines_side_by_side_seeks_per_s": side,
        "engines_side_by_side_timings_s": pairs,
        "engines_scaling": None if side is None else side / (workers / eng_wall),
        "campaign_path_efficiency": None if side is None else rate / side,
        "campaign_cpu_efficiency": eng_cpu * seeks / full["cpu_s"],
        # the start-up apart: the first chunk on disk after the call (workers starting, kernels
        # loading), and the rate once every worker has finished its first chunk
        "campaign_first_chunk_s": full["first_chunk_s"],
        "campaign_steady_seeks_per_s": full["steady_seeks_per_s"],
        "campaign_steady_path_efficiency": (None if side is None or full["steady_seeks_per_s"] is None
                                            else full["steady_seeks_per_s"] / side),
        "campaign_kernels_compiled": int(full["kernels_compiled"] + quarter["kernels_compiled"]),
        # the engine's one-time load in a fresh process (best of the repeats), and the share of
        # the campaign's timed window it is: the workers wait for it together (numba's lock)
        "campaign_engine_load_s": load,
        "campaign_engine_load_share": load / float(full["compute_s"]),
        "campaign_engine_loads": loads,
        "campaign_engine_load_kernels_compiled": int(sum(int(r["kernels_compiled"]) for r in loads)),
        "campaign_peak_rss_mb": peak(full),
        "campaign_rss_growth_mb": peak(full) - peak(quarter),
        "campaign_runs": runs,
        "campaign_verified": bool(full["verified"] and quarter["verified"]),
        "campaign_left_files": left,
        "campaign_target": {"efficiency_min": EFFICIENCY_TARGET},
        "campaign_meets_target": bool(eff >= EFFICIENCY_TARGET),
    }
