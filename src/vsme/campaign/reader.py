"""Reading finished campaigns: the manifest, and the table streamed in batches.

:func:`open_campaign` checks a directory holds a complete campaign and parses its
configuration; :func:`iter_batches` streams the chunk files in seek-id order, a
bounded batch of rows at a time and only the columns asked for (memory does not grow
with the number of seeks, nor with the chunk size); :func:`iter_paired` streams two
campaigns side by side, aligned by seek id, and checks on every row that they hold
the same seeks (equal seek ids and per-seek parameters).

Every chunk is verified before its rows are used (content against its SHA-256 checksum,
checksum against the manifest): a reader never uses damaged data. Every problem is a
:class:`~vsme.ConfigError` naming the argument (``DIR_A``...) and the file, one line.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .._errors import ConfigError, VsmeError
from ..config.loader import Config, parse_config
from ..simulate.population import PARAM_COLUMNS, Population
from . import store
from .manifest import load_manifest

__all__ = ["Campaign", "open_campaign", "campaign_from_manifest", "iter_batches", "iter_paired", "BATCH_ROWS"]

#: Rows per streamed batch (about 0.5 MB per float64 column).
BATCH_ROWS = 65536

Columns = dict[str, np.ndarray]


@dataclass(frozen=True)
class Campaign:
    """A complete campaign on disk.

    Attributes
    ----------
    path : Path
        Its directory.
    name : str
        The argument it was given as (``DIR_A``, ``--out``...), for error messages.
    manifest : dict
        The manifest as read.
    config : Config
        The configuration it was run with.
    population : Population
        Its ``[population]`` section, validated.
    seeks, chunk_size, seed : int
    fingerprint : str
    """

    path: Path
    name: str
    manifest: dict[str, Any]
    config: Config
    population: Population
    seeks: int
    chunk_size: int
    seed: int
    fingerprint: str

    def chunk_files(self) -> list[tuple[int, int, Path]]:
        """``(start, stop, path)`` of every chunk, in seek-id order."""
        return [(a, b, store.chunk_path(self.path, a, b)) for a, b in store.chunk_ranges(self.seeks, self.chunk_size)]


def _positive_int(m: dict[str, Any], key: str, path: Path, name: str) -> int:
    v = m.get(key)
    if isinstance(v, bool) or not isinstance(v, int) or v < 1:
        raise ConfigError(name, f"{path / store.MANIFEST}: '{key}' must be an integer >= 1, got {v!r}")
    return v


def campaign_from_manifest(path: str | Path, manifest: dict[str, Any], name: str = "DIR") -> Campaign:
    """A :class:`Campaign` of ``path`` from a manifest already in memory (fields checked).

    Raises
    ------
    ConfigError
        A field is missing or of the wrong type, or the stored configuration is invalid.
    """
    p, m = Path(path), manifest
    seeks = _positive_int(m, "seeks", p, name)
    chunk = _positive_int(m, "chunk_size", p, name)
    ident, fp = m.get("identity"), m.get("fingerprint")
    if not isinstance(ident, dict) or not isinstance(ident.get("config"), dict) or not isinstance(fp, str):
        raise ConfigError(name, f"{p / store.MANIFEST}: no campaign identity (config, seed) or fingerprint")
    seed = ident.get("seed")
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise ConfigError(name, f"{p / store.MANIFEST}: 'identity.seed' must be an integer, got {seed!r}")
    try:
        over = m.get("config_overrides")
        marked = {sec: list(kv) for sec, kv in over.items() if isinstance(kv, dict)} if isinstance(over, dict) else {}
        cfg = parse_config(ident["config"], source=str(p / store.MANIFEST), given=marked)
        pop = Population.from_config(cfg)
    except VsmeError as exc:
        raise ConfigError(name, f"{p / store.MANIFEST}: stored configuration is invalid ({exc})") from None
    return Campaign(p, name, m, cfg, pop, seeks, chunk, seed, fp)


def open_campaign(path: str | Path, name: str = "DIR") -> Campaign:
    """Open the campaign in ``path``; every chunk of its manifest must be on disk.

    Parameters
    ----------
    path : path
        Campaign directory (``vsme campaign --out``).
    name : str
        Name of the argument, used in error messages.

    Returns
    -------
    Campaign

    Raises
    ------
    ConfigError
        Not a directory, no or damaged manifest, invalid stored configuration, or a
        chunk file missing (the campaign is unfinished).
    """
    p = Path(path)
    if not p.is_dir():
        raise ConfigError(name, f"{p} is not a directory" if p.exists() else f"{p} does not exist")
    try:
        m = load_manifest(p)
    except ConfigError as exc:
        raise ConfigError(name, exc.reason) from None
    if m is None:
        raise ConfigError(name, f"{p} holds no campaign (no {store.MANIFEST})")
    c = campaign_from_manifest(p, m, name)
    chunks = m.get("chunks")
    listed: list[Any] = chunks if isinstance(chunks, list) else []
    unlisted = [f for _, _, f in c.chunk_files() if f.name not in listed]
    if unlisted:
        total = len(store.chunk_ranges(c.seeks, c.chunk_size))
        raise ConfigError(name, f"the campaign in {p} did not finish ({len(unlisted)} of {total} chunks not recorded "
                                "in its manifest, "
                                f"first {unlisted[0].name}); finish it with vsme campaign --resume")
    missing = [f for _, _, f in c.chunk_files() if not f.is_file()]
    if missing:
        raise ConfigError(
            name,
            f"the campaign in {p} is incomplete ({len(missing)} of "
            f"{len(store.chunk_ranges(c.seeks, c.chunk_size))} chunk files missing, first {missing[0].name}); "
            "finish it with vsme campaign --resume",
        )
    return c


def iter_batches(c: Campaign, columns: Sequence[str], batch_rows: int = BATCH_ROWS) -> Iterator[Columns]:
    """Stream the table of ``c`` in seek-id order, ``seek_id`` plus ``columns``.

    Every chunk is verified before any of its rows is used, as ``vsme campaign
    --verify`` does (:func:`~vsme.campaign.store.read_chunk`): read completely, its
    fingerprint, row count and seek ids, its content against its SHA-256 checksum,
    that checksum against the one the manifest recorded, and its ``status`` column
    (:class:`~vsme.simulate.status.SeekStatus` codes of the meaning its field metadata
    declares, if any); a chunk that fails is an error naming it. Memory holds one chunk
    at a time.

    Yields
    ------
    dict of str to ndarray
        At most ``batch_rows`` rows of each column.

    Raises
    ------
    ConfigError
        Naming the campaign's argument: a chunk fails verification, or lacks a column.
    """
    cols = ["seek_id"] + [x for x in dict.fromkeys(columns) if x != "seek_id"]
    sums = c.manifest.get("sha256")
    sums = sums if isinstance(sums, dict) else {}
    for a, b, path in c.chunk_files():
        expected = sums.get(path.name)
        if not isinstance(expected, str):
            raise ConfigError(c.name, f"{path.name} of {c.path} has no checksum in the manifest (the campaign did not "
                                      "finish); finish it with vsme campaign --resume")
        chk, table = store.read_chunk(path, a, b, c.fingerprint, expected)
        if not chk.ok:
            raise ConfigError(c.name, f"{path} is {chk.reason}: refused, nothing of {c.path} was used; vsme campaign "
                                      "--verify names every damaged chunk and --resume recomputes them")
        absent = [x for x in cols if x not in table.column_names]
        if absent:
            raise ConfigError(c.name, f"{path} has no column {absent[0]!r}")
        for rb in table.select(cols).to_batches(max_chunksize=batch_rows):
            yield {x: rb.column(x).to_numpy(zero_copy_only=False) for x in cols}
        del table


def _take(batch: Columns, n: int) -> tuple[Columns, Columns]:
    return {k: v[:n] for k, v in batch.items()}, {k: v[n:] for k, v in batch.items()}


def iter_paired(a: Campaign, b: Campaign, columns: Sequence[str],
                batch_rows: int = BATCH_ROWS) -> Iterator[tuple[Columns, Columns]]:
    """Stream two campaigns over the same seek ids side by side.

    The two may have different chunk sizes; rows are aligned by seek id. On every row
    the seek id and every per-seek parameter (:data:`~vsme.simulate.population.PARAM_COLUMNS`)
    must be equal in both, else the campaigns do not hold the same seeks.

    Yields
    ------
    (cols_a, cols_b) : tuple of dict
        Equal-length batches of ``seek_id``, the parameters and ``columns``.

    Raises
    ------
    ConfigError
        Different numbers of seeks, or a seek whose parameters differ (naming it).
    """
    if a.seeks != b.seeks:
        raise ConfigError(b.name, f"{b.path} holds {b.seeks} seeks, {a.path} {a.seeks}: not the same seek ids")
    cols = list(dict.fromkeys(list(PARAM_COLUMNS) + list(columns)))
    ga, gb = iter_batches(a, cols, batch_rows), iter_batches(b, cols, batch_rows)
    ba: Columns = {}
    bb: Columns = {}
    while True:
        if not ba or ba["seek_id"].size == 0:
            ba = next(ga, {})
        if not bb or bb["seek_id"].size == 0:
            bb = next(gb, {})
        if not ba or not bb:
            if ba or bb:  # pragma: no cover - equal seek counts and validated chunks end together
                raise ConfigError(b.name, "the campaigns end at different seek ids")
            return
        n = min(ba["seek_id"].size, bb["seek_id"].size)
        xa, ba = _take(ba, n)
        xb, bb = _take(bb, n)
        for col in ["seek_id"] + list(PARAM_COLUMNS):
            if not np.array_equal(xa[col], xb[col]):
                i = int(np.flatnonzero(xa[col] != xb[col])[0])
                raise ConfigError(b.name, f"seek {int(xa['seek_id'][i])}: {col} is {xa[col][i]!r} in {a.path} and "
                                          f"{xb[col][i]!r} in {b.path}; the campaigns do not hold the same seeks")
        yield xa, xb
