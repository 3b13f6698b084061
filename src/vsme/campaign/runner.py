"""Resumable Monte-Carlo campaigns over a seek population.

>>> import tempfile
>>> from vsme.config.loader import parse_config
>>> cfg = parse_config({"population": {"distance_max_tracks": 100.0, "temperature": "normal"}})
>>> with tempfile.TemporaryDirectory() as d:
...     res = run_campaign(cfg, seeks=64, seed=1, out=d + "/c", workers=1)
>>> res.summary["seeks"], res.chunks_computed
(64, 1)

A campaign of ``N`` seeks is the seek ids ``0 .. N - 1`` of a population, cut into
chunks of ``chunk_size`` ids. Each chunk is computed by a backend (this process,
on one numba thread or on ``workers``, or a Dask cluster), written atomically as one Parquet file, then
recorded in the manifest with its SHA-256 checksum. Because every row is a pure
function of ``(config, seed, seek_id)``, the table (all chunks in id order) is
identical for any number of workers, any chunk size, and any interruption followed
by ``resume=True``; a resume verifies every chunk file already on disk (see
:func:`~vsme.campaign.store.validate_chunk`: content against its checksum, checksum
against the manifest) and recomputes the ones that are corrupt, truncated, changed
or foreign, saying how many.

One process owns a campaign directory for the whole run
(:class:`~vsme.campaign.lock.CampaignLock`); a second one is refused with the owner
named. Nothing is deleted unless the manifest proves it is not part of the
campaign: a chunk superseded when a resume extends the campaign. A directory with
chunk files but no manifest, or with a manifest that does not check
(:func:`~vsme.campaign.manifest.check_manifest`), is refused as it is.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import pyarrow as pa

from .._errors import ConfigError, ParameterError, VsmeError
from .._jit import kernels_cached
from .._paths import check_name, output_dir, show_path
from .._progress import Progress, announce_compilation
from .._validate import as_float, as_int
from .._version import __version__
from ..config.loader import Config
from ..simulate.controllers import check_controller
from . import store
from .backend import (
    DEFAULT_SCHEDULER_TIMEOUT,
    MAX_SCHEDULER_TIMEOUT,
    MAX_WORKERS,
    Backend,
    check_scheduler_address,
    make_backend,
)
from .lock import LOCK_FILE, CampaignLock
from .manifest import MAX_CHUNK_SIZE, MAX_SEED, MAX_SEEKS, check_layout, load_manifest
from .summary import write_summary
from .worker import COLUMNS, ChunkTask, column_types, compute_chunk, config_data, config_json, prepare

__all__ = ["run_campaign", "CampaignResult", "read_table", "default_chunk_size", "DEFAULT_CHUNK_SIZE"]

DEFAULT_CHUNK_SIZE = 10_000
_MANIFEST_EVERY_S = 1.0
_SHOWN = 5


@dataclass
class CampaignResult:
    """What :func:`run_campaign` did.

    Attributes
    ----------
    out : Path
    seeks, chunk_size : int
    chunks_reused : int
        Chunk files found on disk and verified (resume).
    chunks_computed : int
    rejected : list of (str, str)
        Chunk files that failed verification (corrupt, changed, foreign), and why;
        they were recomputed.
    summary : dict
        :func:`~vsme.campaign.summary.summarize` of the complete campaign.
    wall_s : float
        Wall time of this session's computation (s).
    """

    out: Path
    seeks: int
    chunk_size: int
    chunks_reused: int = 0
    chunks_computed: int = 0
    rejected: list[tuple[str, str]] = field(default_factory=list)
    summary: dict[str, Any] = field(default_factory=dict)
    wall_s: float = 0.0


def default_chunk_size(seeks: int) -> int:
    """``min(10000, max(256, ceil(seeks / 16)))``: at least 16 chunks to share among
    workers when the campaign is small, at most 10000 seeks (about 1 MB) per file;
    larger when that would make more than
    :data:`~vsme.campaign.manifest.MAX_CHUNKS` chunks."""
    from .manifest import MAX_CHUNKS

    return max(min(DEFAULT_CHUNK_SIZE, max(256, -(-seeks // 16))), -(-seeks // MAX_CHUNKS))


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def _note(text: str) -> None:
    sys.stderr.write(f"vsme campaign: {text}\n")


def _progress(total: int, initial: int, enabled: bool) -> Progress:
    """The campaign's progress (:mod:`vsme._progress`: a bar on a terminal, a line every
    few seconds in a log, nothing with ``--quiet``); the first run says it compiles the
    kernels."""
    bar = Progress("campaign", total=total, unit="seek", initial=initial, quiet=not enabled)
    announce_compilation(bar, kernels_cached())
    return bar


def _ours(p: Path) -> bool:
    """What vsme itself puts in a campaign directory before its manifest exists: the
    chunk directory, the lock (whose content :class:`~vsme.campaign.lock.CampaignLock`
    checks) and temporaries proven vsme's (:func:`~vsme.campaign.store.is_temporary`)."""
    return (p.name == store.CHUNK_DIR and p.is_dir() and not p.is_symlink()) or p.name == LOCK_FILE \
        or store.is_temporary(p)


def _precheck(out: Path, resume: bool) -> None:
    """Refuse an ``--out`` that cannot hold this campaign, reading only (before the lock)."""
    try:
        if out.exists() and not out.is_dir():
            raise ConfigError("--out", f"{show_path(out)} exists and is not a directory")
        if not out.is_dir():
            return
        if (out / store.MANIFEST).exists():
            if not resume:
                raise ConfigError("--out", f"{show_path(out)} already holds a campaign; pass --resume to continue it, "
                                           "or choose another --out")
            return
        _refuse_orphans(out)
        if any(not _ours(p) for p in out.iterdir()):
            raise ConfigError("--out", f"{show_path(out)} is not empty and holds no campaign; choose a new or empty "
                                       "directory")
    except OSError as exc:
        raise ConfigError("--out", f"cannot read {show_path(out)} ({exc.strerror or exc})") from None


def _refuse_orphans(out: Path) -> None:
    n = sum(1 for _ in store.iter_chunk_files(out))
    if n:
        raise ConfigError("--out", f"{show_path(out)} holds {n} chunk file(s) but no {store.MANIFEST}, so which "
                                   "campaign they belong to is unknown; nothing was deleted: restore the manifest, or "
                                   "move the chunks away")


def _remove_if_unused(out: Path) -> None:
    """Undo the directory this run created when it wrote nothing (no manifest)."""
    if (out / store.MANIFEST).exists():
        return
    for p in (out / LOCK_FILE, out / store.CHUNK_DIR, out):
        try:
            if p.is_file():
                p.unlink()
            elif p.is_dir():
                p.rmdir()  # only if empty
        except OSError:
            return


def run_campaign(
    cfg: Config,
    *,
    seeks: int,
    out: str | Path,
    seed: int = 0,
    workers: int | None = None,
    scheduler: str | None = None,
    resume: bool = False,
    chunk_size: int | None = None,
    progress: bool = False,
    backend: Backend | None = None,
    on_chunk: Callable[[int, int], None] | None = None,
    scheduler_timeout: float = DEFAULT_SCHEDULER_TIMEOUT,
    controller: str = "python",
) -> CampaignResult:
    """Run (or resume) a campaign and write its summary.

    Parameters
    ----------
    cfg : Config
        Validated configuration; ``[population]`` describes the seeks.
    seeks : int
        Number of seeks ``N`` (ids ``0 .. N - 1``), 1 .. :data:`~vsme.campaign.manifest.MAX_SEEKS`.
        A resume may extend ``N`` (never shrink it); the old short last chunk is then
        recomputed.
    out : path
        Campaign directory (created); locked for the whole run.
    seed : int
        Seed of every random number of the campaign (0 .. 2**63 - 1).
    workers : int, optional
        Local workers: numba threads of this process, each chunk's seeks shared among
        them (:class:`~vsme.campaign.backend.LocalThreads`; 1: one thread), at most
        :data:`~vsme.campaign.backend.MAX_WORKERS`. Default: one per CPU.
    scheduler : str, optional
        Address of a Dask ``distributed`` scheduler (excludes ``workers``).
    resume : bool
        Continue the campaign in ``out``: reuse verified chunks, recompute the others.
        Refused (``ConfigError``) when the configuration, seed or vsme version differ.
    chunk_size : int, optional
        Seeks per chunk, at most :data:`~vsme.campaign.manifest.MAX_CHUNK_SIZE`
        (default :func:`default_chunk_size`; on resume, the campaign's own).
    progress : bool
        Show the progress on stderr (:mod:`vsme._progress`: a bar on a terminal, a line
        every few seconds elsewhere) and say when the kernels are compiled (first run).
    backend : Backend, optional
        A ready backend (overrides ``workers`` and ``scheduler``; not closed here).
    on_chunk : callable, optional
        Called as ``on_chunk(start, stop)`` after each chunk is safely on disk.
    scheduler_timeout : float
        Seconds to reach the scheduler (``--scheduler-timeout``), > 0.
    controller : {"python", "c-double", "c-float", "c-fixed"}
        The controller in the loop (``--controller``, :mod:`vsme.simulate.controllers`);
        part of the campaign's identity when it is not ``python``.

    Returns
    -------
    CampaignResult

    Raises
    ------
    ParameterError
        Bad ``seeks``, ``seed``, ``workers``, ``chunk_size``, or both ``workers`` and
        ``scheduler``.
    ConfigError
        ``out`` holds another campaign (or, without ``resume``, any campaign), is in
        use by another process, holds chunks without a manifest, or its manifest does
        not check.
    StorageError
        A file could not be written (disk full...): nothing half-written is left, the
        manifest lists only chunks on disk, and a resume continues.
    SimulationError
        The backend failed mid-run (a worker died, the scheduler was lost).
    """
    seeks = as_int(seeks, "--seeks", lo=1, hi=MAX_SEEKS)
    seed = as_int(seed, "--seed", lo=0, hi=MAX_SEED)
    if workers is not None:
        workers = as_int(workers, "--workers", lo=1, hi=MAX_WORKERS)
    if backend is None and scheduler is not None:
        if workers is not None:
            raise ParameterError("--workers", "cannot be combined with --scheduler (the cluster decides the workers)")
        check_scheduler_address(scheduler)
        as_float(scheduler_timeout, "--scheduler-timeout", lo=0.0, lo_open=True, hi=MAX_SCHEDULER_TIMEOUT)
    if chunk_size is not None:
        chunk_size = as_int(chunk_size, "--chunk-size", lo=1, hi=MAX_CHUNK_SIZE)
        check_layout(seeks, chunk_size)
    out = check_name(out, "--out")
    data = config_data(cfg)
    controller = check_controller(controller)
    identity = store.campaign_identity(data, seed, __version__, controller)
    # validate the configuration here, before any worker starts or any file is written
    prepare(cfg)[1].check_controller(controller)
    _precheck(out, resume)
    created = not out.exists()
    output_dir(out, "--out")
    lock = CampaignLock(out)
    try:
        lock.acquire()
        notes = [f"took over the stale lock of {lock.describe_stale()}: that process is gone"] if lock.stale else []
        return _run_locked(cfg, data, identity, out=out, seeks=seeks, seed=seed, workers=workers, scheduler=scheduler,
                           resume=resume, chunk_size=chunk_size, progress=progress, backend=backend,
                           on_chunk=on_chunk, scheduler_timeout=scheduler_timeout, notes=notes,
                           controller=controller)
    finally:
        lock.release()
        if created:
            _remove_if_unused(out)


def _run_locked(cfg: Config, data: dict[str, Any], identity: dict[str, Any], *, out: Path, seeks: int, seed: int,
                workers: int | None, scheduler: str | None, resume: bool, chunk_size: int | None, progress: bool,
                backend: Backend | None, on_chunk: Callable[[int, int], None] | None,
                scheduler_timeout: float, notes: list[str], controller: str = "python") -> CampaignResult:
    """:func:`run_campaign` once the directory is locked: the manifest read here is authoritative.
    ``notes`` are printed once the campaign is known to go ahead (an error is one line)."""
    fp = store.fingerprint(identity)
    manifest = load_manifest(out)
    old_grid: set[tuple[int, int]] = set()
    if manifest is None:
        _refuse_orphans(out)
        chunk_size = default_chunk_size(seeks) if chunk_size is None else chunk_size
        manifest = {"format": store.FORMAT, "created": _now(), "fingerprint": fp, "identity": identity,
                    "config_source": cfg.source, "config_overrides": cfg.overrides, "chunk_size": chunk_size,
                    "seeks": seeks, "chunks": [], "sha256": {}, "sessions": []}
    else:
        if not resume:
            raise ConfigError("--out", f"{show_path(out)} already holds a campaign; pass --resume to continue it, "
                                       "or choose another --out")
        if manifest["fingerprint"] != fp:
            raise ConfigError("--resume", f"{show_path(out)} holds a campaign with a different configuration or "
                                          f"seed ({store.describe_mismatch(manifest['identity'], identity)}); "
                                          "use the original config and --seed, or another --out")
        if seeks < manifest["seeks"]:
            raise ParameterError("--seeks", f"the campaign in {show_path(out)} has {manifest['seeks']} seeks; a "
                                            f"resume may extend it but not shrink it (got {seeks})")
        if chunk_size is None:
            chunk_size = int(manifest["chunk_size"])
        elif chunk_size != manifest["chunk_size"]:
            raise ParameterError(
                "--chunk-size",
                f"the campaign in {show_path(out)} uses chunks of "
                f"{manifest['chunk_size']} seeks; resume with the same --chunk-size or "
                "omit it",
            )
        old_grid = set(store.chunk_ranges(int(manifest["seeks"]), chunk_size))
    check_layout(seeks, chunk_size)
    for text in notes:
        _note(text)
    # under the lock: only a dead writer's temporaries are left; they are removed when
    # proven vsme's, anything else vsme did not write is named and left alone
    gone = store.clean_temporaries(out)
    if gone:
        _note(f"removed {len(gone)} temporary file(s) an interrupted run left: "
              + ", ".join(p.name + ("/" if p.suffix == "" and p.name.startswith(".figures-") else "")
                          for p in gone[:_SHOWN]))
    ranges = store.chunk_ranges(seeks, chunk_size)
    alien = [p for p in store.survey(out, set(ranges) | old_grid).foreign]
    if alien:
        _note(f"left alone {len(alien)} file(s) vsme did not write: "
              + ", ".join(str(p.relative_to(out)) for p in alien[:_SHOWN]))
    wanted = set(ranges)
    schema = store.arrow_schema(column_types(), fp)
    result = CampaignResult(out=out, seeks=seeks, chunk_size=chunk_size)
    recorded = dict(manifest["sha256"])
    sums: dict[str, str] = {}
    done: set[tuple[int, int]] = set()
    for a, b, p in store.iter_chunk_files(out):
        if (a, b) not in wanted:
            if (a, b) in old_grid:  # the manifest's chunk, superseded by the extension
                # removed only when proven the manifest's own: listed there and verified against its checksum
                # (a file of that name that is not, whatever it is, is named and left alone)
                chk = store.validate_chunk(p, a, b, schema, expected=recorded.get(p.name)) \
                    if p.name in recorded else store.ChunkCheck(False, "not listed in the manifest")
                if chk.ok:
                    p.unlink()
                    _note(f"removed {p.name}: the campaign grew from {manifest['seeks']} to {seeks} seeks")
                else:
                    _note(f"left {p.name} alone: the campaign grew past it, but it is {chk.reason}, so it is not "
                          "proven the campaign's own chunk")
            else:
                _note(f"left {p.name} alone: it is not a chunk of this campaign")
            continue
        chk = store.validate_chunk(p, a, b, schema, expected=recorded.get(p.name))
        if chk.ok:
            done.add((a, b))
            sums[p.name] = chk.sha256
        else:
            result.rejected.append((p.name, chk.reason))
    result.chunks_reused = len(done)
    for name, why in result.rejected[:_SHOWN]:
        _note(f"{name} is {why}; recomputing it")
    if result.rejected:
        _note(f"{len(result.rejected)} of {len(result.rejected) + len(done)} chunk(s) on disk failed verification and "
              f"will be recomputed; {len(done)} verified and reused")
    manifest["seeks"] = seeks

    def save_manifest() -> None:
        names = [store.chunk_path(out, a, b).name for a, b in ranges if (a, b) in done]
        manifest["chunks"] = names
        manifest["sha256"] = {n: sums[n] for n in names}
        manifest["updated"] = _now()
        store.atomic_write_json(out / store.MANIFEST, manifest)

    todo = [r for r in ranges if r not in done]
    own = backend is None
    # the backend first: a campaign that cannot start (unreachable scheduler) leaves no manifest
    bk = (make_backend(workers, scheduler, scheduler_timeout) if own else backend) if todo else None
    try:
        save_manifest()
    except BaseException:
        if own and bk is not None:
            bk.close()
        raise
    session: dict[str, Any] = {"started": _now(), "seeks_computed": 0, "chunks_computed": 0,
                               "chunks_reused": result.chunks_reused, "chunks_rejected": len(result.rejected)}
    t0 = time.perf_counter()
    if todo:
        assert bk is not None
        _compute(bk, own, todo, data, seed, out, schema, done, sums, session, save_manifest, progress, seeks,
                 on_chunk, manifest, t0, controller)
    result.chunks_computed = session["chunks_computed"]
    result.wall_s = time.perf_counter() - t0
    result.summary = write_summary(out, manifest)
    return result


def _compute(bk: Backend, own: bool, todo: list[tuple[int, int]], data: dict[str, Any], seed: int, out: Path,
             schema: Any, done: set[tuple[int, int]], sums: dict[str, str], session: dict[str, Any],
             save_manifest: Callable[[], None], progress: bool, seeks: int,
             on_chunk: Callable[[int, int], None] | None, manifest: dict[str, Any], t0: float,
             controller: str = "python") -> None:
    """Compute the missing chunks; the manifest lists exactly the chunks on disk, however it ends."""
    cfg_json = config_json(data)
    tasks = (ChunkTask(cfg_json, seed, a, b, __version__, controller=controller) for a, b in todo)
    session.update(bk.describe())
    bar = _progress(seeks, sum(b - a for a, b in done), progress)
    last_save = time.perf_counter()
    failed = False
    try:
        for task, cols in bk.imap_unordered(compute_chunk, tasks):
            path, digest = store.write_chunk(out, task.start, task.stop, cols, schema)
            sums[path.name] = digest
            done.add((task.start, task.stop))
            n = task.stop - task.start
            session["seeks_computed"] += n
            session["chunks_computed"] += 1
            bar.update(n)
            if time.perf_counter() - last_save >= _MANIFEST_EVERY_S:
                save_manifest()
                last_save = time.perf_counter()
            if on_chunk is not None:
                on_chunk(task.start, task.stop)
    except BaseException:
        failed = True
        session["interrupted"] = True
        raise
    finally:
        bar.close()
        if own:
            bk.close()
        wall = time.perf_counter() - t0
        session["wall_s"] = wall
        session["seeks_per_s"] = session["seeks_computed"] / wall if wall > 0 and math.isfinite(wall) else None
        manifest["sessions"].append(session)
        try:
            save_manifest()
        except VsmeError:
            if not failed:
                raise
            # already failing (e.g. a full disk): the manifest on disk is the last one saved, and the chunks
            # written since carry their own checksums, which a resume verifies


def read_table(out: str | Path, columns: list[str] | None = None) -> Any:
    """The whole campaign table (``pyarrow.Table``, rows in seek-id order).

    For inspection and tests: it holds every row in memory; for large campaigns
    stream it with :func:`vsme.campaign.reader.iter_batches`. Every chunk is verified
    first (content against its SHA-256 checksum, checksum against the manifest).

    Raises
    ------
    ConfigError
        No complete campaign in ``out``, or a chunk that fails verification (naming it).
    """
    from .reader import iter_batches, open_campaign

    c = open_campaign(out, "out")
    cols = list(COLUMNS) if columns is None else list(columns)
    parts = [pa.table(b) for b in iter_batches(c, cols)]
    return pa.concat_tables(parts).select(cols)
