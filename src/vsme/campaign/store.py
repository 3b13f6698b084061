"""On-disk layout of a campaign: Parquet chunks and a JSON manifest, written atomically.

::

    DIR/manifest.json                          config, seed, fingerprint, chunks, sessions
    DIR/chunks/chunk-000000000000-000000010000.parquet   seeks 0 .. 9999, one row per seek
    DIR/summary.json, DIR/summary.html         written when every chunk is on disk

Every file is written to a temporary name in the same directory, flushed to disk and
renamed over its final name (``os.replace``, atomic on POSIX), so a reader, a full
disk or a ``kill -9`` never leaves a half-written file under a final name. Every
chunk carries the SHA-256 of its content (:func:`content_digest`: the column names,
types and values, independent of the Parquet encoding) in its own metadata, written
in the same atomic rename as the chunk, and the manifest records it again once the
chunk is done. A chunk file is trusted only after :func:`validate_chunk` has read it
completely: schema, row count, the exact ``seek_id`` range, the campaign
fingerprint, its content against its checksum, that checksum against the
manifest's, and its ``status`` column: :class:`~vsme.simulate.status.SeekStatus`
codes, as the column's field metadata declares (:data:`FIELD_METADATA`).
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import tempfile
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from .._errors import ConfigError
from .._paths import atomic_write, describe_os_error, show_path
from .._validate import clip, shorten
from ..simulate.status import STATUS_FIELD_METADATA, check_status, check_status_metadata

__all__ = [
    "MANIFEST", "CHUNK_DIR", "chunk_ranges", "chunk_path", "arrow_schema", "write_chunk", "validate_chunk",
    "read_chunk", "atomic_write_bytes", "atomic_write_json", "read_manifest", "fingerprint", "campaign_identity",
    "describe_mismatch", "iter_chunk_files", "clean_temporaries", "survey", "Survey", "content_digest", "chunk_digest",
    "ChunkCheck", "MAX_CHUNK_BYTES", "FIELD_METADATA", "CHUNK_COMPRESSION", "FIGURE_FILES", "is_temporary",
]

MANIFEST = "manifest.json"
CHUNK_DIR = "chunks"
#: Manifest format: 2 since chunks carry SHA-256 checksums (format 1 had none).
FORMAT = 2
#: Largest chunk file read (bytes); a larger file is not a chunk of vsme.
MAX_CHUNK_BYTES = 1 << 28
#: Largest manifest read (bytes).
MAX_MANIFEST_BYTES = 1 << 26
#: Parquet codec of the chunks written. LZ4 writes a chunk of 10,000 seeks in about half the
#: CPU time of zstd (1.3 against 2.4 ms, best of 20, ``benchmarks/chunk_codecs.py``) for files
#: about a quarter larger (0.053 against 0.042 MB per 1000 seeks): the campaign's own
#: thread shares the cores with its workers, so its time is the engines' time. Readers take
#: any codec (chunks written with zstd before are read as they are).
CHUNK_COMPRESSION = "lz4"
_META_KEY = b"vsme.campaign"
_SUM_KEY = b"vsme.sha256"
_CHUNK_RE = re.compile(r"^chunk-(\d{12})-(\d{12})\.parquet$")
#: Sections that do not change what a campaign simulates (excluded from its fingerprint).
NON_SIM_SECTIONS = ("tune",)
#: Field metadata of the chunk columns whose values have a declared meaning: ``status``
#: holds :class:`~vsme.simulate.status.SeekStatus` codes
#: (:data:`~vsme.simulate.status.STATUS_FIELD_METADATA`: ``vsme.enum`` ``vsme.SeekStatus``,
#: ``vsme.values`` ``0=ok,1=saturated,2=diverged,3=unsettled``). Chunks written before
#: the column carried it have none and are read as before; the content checksum
#: (:func:`content_digest`) does not cover metadata, so it is the same either way.
FIELD_METADATA: dict[str, dict[bytes, bytes]] = {"status": STATUS_FIELD_METADATA}


def chunk_ranges(seeks: int, chunk_size: int) -> list[tuple[int, int]]:
    """``[(start, stop), ...]`` covering ``0 .. seeks - 1`` in chunks of ``chunk_size``."""
    return [(a, min(a + chunk_size, seeks)) for a in range(0, seeks, chunk_size)]


def chunk_path(out: Path, start: int, stop: int) -> Path:
    """Path of the chunk file of seeks ``start .. stop - 1``."""
    return out / CHUNK_DIR / f"chunk-{start:012d}-{stop:012d}.parquet"


def iter_chunk_files(out: Path) -> Iterator[tuple[int, int, Path]]:
    """Chunk files present in ``out`` (any range), sorted by start."""
    d = out / CHUNK_DIR
    if not d.is_dir():
        return iter(())
    found = []
    for p in d.iterdir():
        m = _CHUNK_RE.match(p.name)
        if m:
            found.append((int(m.group(1)), int(m.group(2)), p))
    return iter(sorted(found))


#: Figures the summary and comparison pages draw (:data:`vsme.campaign.summary.FIGURES`,
#: :data:`vsme.campaign.compare.FIGURES`; a test keeps the three equal).
FIGURE_FILES = frozenset({"summary_offtrack_distance.png", "summary_settle_cdf.png", "summary_offtrack_conditions.png",
                          "summary_failures.png", "summary_offtrack_matrix.png", "compare_bins.png",
                          "compare_settle_cdf.png", "compare_offtrack_distance.png"})
#: Files of a campaign directory besides its figures and chunks.
_OWN_FILES = frozenset({MANIFEST, "campaign.lock", "summary.json", "summary.html", "compare.json", "compare.html"})
#: Temporary names vsme writes (:func:`vsme._paths.atomic_write`, :func:`tempfile.mkstemp`
#: and :func:`tempfile.mkdtemp` add 8 characters of ``[a-z0-9_]``): a file ``.NAME.XXXXXXXX.tmp``
#: of a file vsme writes there (NAME one of its own files, a chunk or a figure), an empty
#: write probe ``.write-test-XXXXXXXX``, a figure directory ``.figures-XXXXXXXX``. A name
#: that only looks like one (``.notes.draft001.tmp``) is not vsme's.
_TMP_FILE_RE = re.compile(r"^\.(.+)\.[a-z0-9_]{8}\.tmp$")
_PROBE_RE = re.compile(r"^\.write-test-[a-z0-9_]{8}$")
_FIG_DIR_RE = re.compile(r"^\.figures-[a-z0-9_]{8}$")


def _temp_target(name: str) -> str | None:
    """The file a temporary named ``name`` was to become, ``None`` if it is not a temporary name."""
    m = _TMP_FILE_RE.match(name)
    return m.group(1) if m else None


def _is_temp_file(p: Path) -> bool:
    """A temporary of a write vsme makes into ``p``'s directory, or its empty write probe."""
    if p.is_symlink() or not p.is_file():
        return False
    if _PROBE_RE.match(p.name):
        return p.stat().st_size == 0  # the probe writes nothing
    target = _temp_target(p.name)
    if target is None:
        return False
    if p.parent.name == CHUNK_DIR:
        return bool(_CHUNK_RE.match(target))
    return target in _OWN_FILES - {"campaign.lock"}


def _is_figure_temp_dir(p: Path) -> bool:
    """A ``.figures-XXXXXXXX`` directory holding nothing but figures vsme draws (or their
    temporary files): proven to be a figure drawing that a kill interrupted."""
    if not (_FIG_DIR_RE.match(p.name) and p.is_dir() and not p.is_symlink()):
        return False
    for q in p.iterdir():
        inner = _temp_target(q.name) or q.name
        if q.is_symlink() or not q.is_file() or inner not in FIGURE_FILES:
            return False
    return True


def is_temporary(p: Path) -> bool:
    """``p`` is proven a temporary of an interrupted vsme writer (:func:`survey`)."""
    return _is_temp_file(p) or _is_figure_temp_dir(p)


@dataclass(frozen=True)
class Survey:
    """What a campaign (or comparison) directory holds besides its own files.

    Attributes
    ----------
    temporaries : list of Path
        Left by a writer that was killed, each proven by its name and content to be
        vsme's (:func:`clean_temporaries` removes them).
    foreign : list of Path
        Files or directories vsme did not write (or chunk files outside this
        campaign's grid): named, never touched.
    """

    temporaries: list[Path]
    foreign: list[Path]

    def describe(self, out: Path) -> str:
        """One clause naming both lists (empty if there is nothing to say)."""
        parts = []
        if self.temporaries:
            names = ", ".join(_rel(p, out) for p in self.temporaries[:3])
            more = f" and {len(self.temporaries) - 3} more" if len(self.temporaries) > 3 else ""
            parts.append(f"{len(self.temporaries)} temporary file(s) left by an interrupted run ({names}{more}), "
                         "which vsme campaign --resume removes")
        if self.foreign:
            names = ", ".join(_rel(p, out) for p in self.foreign[:3])
            more = f" and {len(self.foreign) - 3} more" if len(self.foreign) > 3 else ""
            parts.append(f"{len(self.foreign)} file(s) vsme did not write ({names}{more}), left alone")
        return "; ".join(parts)


def _rel(p: Path, out: Path) -> str:
    try:
        name = str(p.relative_to(out))
    except ValueError:  # pragma: no cover - the survey lists entries of out only
        name = str(p)
    return shorten(name + ("/" if p.is_dir() else ""), 80)


def survey(out: Path, grid: Iterable[tuple[int, int]] | None = None) -> Survey:
    """The temporaries and the foreign files of ``out`` and ``out/chunks`` (read only).

    ``grid``: the chunk ranges of the campaign; a chunk file outside it is foreign (a
    resume that grows a campaign removes the manifest's own superseded chunks itself).
    """
    temps: list[Path] = []
    foreign: list[Path] = []
    want = None if grid is None else set(grid)
    for d in (out, out / CHUNK_DIR):
        if not d.is_dir():
            continue
        for p in sorted(d.iterdir()):
            if is_temporary(p):
                temps.append(p)
            elif d == out and (p.name in _OWN_FILES or p.name == CHUNK_DIR and p.is_dir()
                               or p.name in FIGURE_FILES and p.is_file()):
                continue
            elif d != out and (m := _CHUNK_RE.match(p.name)) and p.is_file() and (
                    want is None or (int(m.group(1)), int(m.group(2))) in want):
                continue
            else:
                foreign.append(p)
    return Survey(temps, foreign)


def clean_temporaries(out: Path) -> list[Path]:
    """Remove what :func:`survey` proves to be temporaries of an interrupted writer (a
    killed summary or chunk writer: ``.NAME.XXXXXXXX.tmp`` files and ``.figures-XXXXXXXX``
    directories of figures only); returns what was removed. Nothing else is touched."""
    gone = []
    for p in survey(out).temporaries:
        if p.is_dir():
            shutil.rmtree(p, ignore_errors=True)
        else:
            p.unlink(missing_ok=True)
        gone.append(p)
    return gone


def arrow_schema(column_types: dict[str, str], fp: str) -> Any:
    """The Arrow schema of a chunk, with the campaign fingerprint in its metadata and the
    meaning of the columns of :data:`FIELD_METADATA` in their field metadata."""

    fields = [pa.field(name, pa.from_numpy_dtype(np.dtype(dt)), nullable=False, metadata=FIELD_METADATA.get(name))
              for name, dt in column_types.items()]
    return pa.schema(fields, metadata={_META_KEY: fp.encode()})


def atomic_write_bytes(path: Path, data: bytes, name: str = "--out") -> None:
    """Write ``data`` to ``path`` atomically (temp file in the same directory, then rename);
    an ``OSError`` becomes a :class:`~vsme.StorageError` naming ``name`` and the path."""
    atomic_write(path, lambda fh: fh.write(data), name)


def _listed_figures(record: Path) -> set[str]:
    """The figure files the page record ``record`` (``summary.json``, ``compare.json``)
    lists: figures an earlier vsme drew there (before :data:`~vsme.report._style.FIGURE_MARK`)."""
    try:
        if record.is_symlink() or not record.is_file() or record.stat().st_size > MAX_MANIFEST_BYTES:
            return set()
        figs = json.loads(record.read_text(encoding="utf-8")).get("figures", [])
        return {str(f["file"]) for f in figs if isinstance(f, dict) and "file" in f}
    except (OSError, UnicodeDecodeError, ValueError, AttributeError, TypeError):
        return set()


def publish_figures(out: Path, draw: Callable[[Path], list[dict[str, Any]]], known: Iterable[str],
                    record: str, name: str = "--out") -> list[dict[str, Any]]:
    """Draw figures into a temporary directory inside ``out`` and rename each into
    place (a reader never sees half a PNG); figure files of ``known`` that this
    drawing did not produce are removed (stale from an earlier run).

    A file of a ``known`` name already in ``out`` is replaced or removed only when it is
    proven vsme's: a figure vsme drew (:func:`~vsme.report._style.drawn_by_vsme`) or one
    that the page record ``out / record`` lists. Anything else there is refused before
    anything is drawn, and nothing is changed.

    Parameters
    ----------
    out : Path
        Directory the figures go to.
    draw : callable
        ``draw(directory) -> [{"file": name, ...}, ...]``.
    known : iterable of str
        Every figure file name the page may have.
    record : str
        File name of the page's JSON record in ``out`` (its ``figures``).
    name : str
        The option that named ``out`` (for the error).

    Raises
    ------
    ConfigError
        A file of a ``known`` name in ``out`` is not proven vsme's (names ``name``).
    """
    from ..report._style import drawn_by_vsme

    known = list(known)
    listed = _listed_figures(out / record)
    present = [out / k for k in known if (out / k).exists() or (out / k).is_symlink()]
    alien = [p for p in present if not (drawn_by_vsme(p) or p.name in listed and p.is_file() and not p.is_symlink())]
    if alien:
        raise ConfigError(name, f"{show_path(alien[0])} is not a figure vsme drew, and this page writes a figure of "
                                "that name; nothing was changed: move it away, or choose another " + name)
    tmp = Path(tempfile.mkdtemp(prefix=".figures-", dir=out))
    try:
        figs = draw(tmp)
        for fg in figs:
            os.replace(tmp / fg["file"], out / fg["file"])
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    drawn = {fg["file"] for fg in figs}
    for p in present:
        if p.name not in drawn:
            p.unlink(missing_ok=True)
    return figs


def atomic_write_json(path: Path, obj: Any, name: str = "--out") -> None:
    """Write ``obj`` as indented JSON, atomically (``ValueError`` for NaN, nothing written)."""
    atomic_write_bytes(path, (json.dumps(obj, indent=1, sort_keys=False, allow_nan=False) + "\n").encode(), name)


def content_digest(table: Any) -> str:
    """SHA-256 (hex) of a table's content: row count, then each column's name, type and
    values (NumPy bytes in the table's column order).

    It depends on the data only, not on how Parquet encoded or compressed it, so the
    digest of a chunk written and read back equals the digest of the table written.
    """
    h = hashlib.sha256(b"vsme-chunk-v1\0" + str(table.num_rows).encode() + b"\0")
    for name in table.column_names:
        a = np.ascontiguousarray(table.column(name).to_numpy())
        h.update(name.encode() + b"\0" + a.dtype.str.encode() + b"\0")
        h.update(a.view(np.uint8).data if a.size else b"")
    return h.hexdigest()


def chunk_digest(schema: Any) -> str | None:
    """The checksum stored in a chunk's schema metadata (``None`` if it has none)."""
    raw = (schema.metadata or {}).get(_SUM_KEY)
    return raw.decode("ascii", "replace") if raw is not None else None


def write_chunk(out: Path, start: int, stop: int, columns: dict[str, np.ndarray], schema: Any) -> tuple[Path, str]:
    """Write one chunk as Parquet, atomically, with its :func:`content_digest` in its
    metadata; returns the path and the digest."""

    table = pa.Table.from_arrays([pa.array(columns[f.name], type=f.type) for f in schema], schema=schema)
    if table.num_rows != stop - start:
        raise ValueError(f"chunk {start}..{stop} has {table.num_rows} rows")
    digest = content_digest(table)
    table = table.replace_schema_metadata({**schema.metadata, _SUM_KEY: digest.encode()})
    path = chunk_path(out, start, stop)
    # no dictionary pages: the columns are floats that rarely repeat, and without them the
    # writer takes half the time and makes smaller files (the content, and so its checksum,
    # does not depend on the encoding or the codec: :data:`CHUNK_COMPRESSION`). The file is
    # encoded in memory and handed to the file in one write (Parquet's many small writes
    # through a Python file object cost about 5 % more of the campaign's main thread)
    def write(fh: Any) -> None:
        sink = pa.BufferOutputStream()
        pq.write_table(table, sink, compression=CHUNK_COMPRESSION, use_dictionary=False)
        fh.write(memoryview(sink.getvalue()))

    atomic_write(path, write, "--out")
    return path, digest


@dataclass(frozen=True)
class ChunkCheck:
    """Outcome of :func:`validate_chunk`: ``ok`` or the ``reason`` it is rejected; the
    verified ``sha256`` of a valid chunk."""

    ok: bool
    reason: str = ""
    sha256: str = ""


def validate_chunk(path: Path, start: int, stop: int, schema: Any, expected: str | None = None) -> ChunkCheck:
    """Read a chunk file completely and check it belongs to this campaign, unchanged.

    Checks: a regular file of at most :data:`MAX_CHUNK_BYTES`, readable Parquet (a
    truncated or corrupt file fails here), the exact schema (field metadata aside) and
    fingerprint, ``stop - start`` rows, ``seek_id == start .. stop - 1``, a SHA-256
    checksum in its metadata that equals the :func:`content_digest` of what was read
    (any changed value fails here), if given the manifest's checksum ``expected`` (a
    chunk rewritten with a new checksum fails here) and, last, a ``status`` column of
    :class:`~vsme.simulate.status.SeekStatus` codes whose field metadata, when it has any,
    declares that meaning (:data:`FIELD_METADATA`; a chunk written before it had none).
    """
    return read_chunk(path, start, stop, schema.metadata[_META_KEY].decode(), expected, schema)[0]


def read_chunk(path: Path, start: int, stop: int, fp: str, expected: str | None,
               schema: Any = None) -> tuple[ChunkCheck, Any]:
    """:func:`validate_chunk` for a reader: the check and, when it passes, the table read.

    ``fp`` is the campaign's fingerprint; ``schema``, if given, must equal the chunk's.
    A reader passes the manifest's checksum as ``expected``: content digest equal to it
    means every column's name, type and values are those the campaign wrote, so the
    schema need not be known.
    """
    try:
        size = path.stat().st_size
    except OSError as exc:
        return ChunkCheck(False, f"unreadable ({describe_os_error(exc)})"), None
    if not path.is_file() or size > MAX_CHUNK_BYTES:
        return ChunkCheck(False, "not a regular file" if not path.is_file() else f"{size} bytes, too large for a "
                                                                                    "chunk"), None
    try:
        table = pq.read_table(path)
    except Exception as exc:  # noqa: BLE001 - any read failure means 'recompute'
        return ChunkCheck(False, f"unreadable ({type(exc).__name__}: {clip(str(exc), 80)})"), None
    if (table.schema.metadata or {}).get(_META_KEY) != fp.encode():
        return ChunkCheck(False, "written by another campaign (fingerprint differs)"), None
    if schema is not None and not table.schema.equals(schema, check_metadata=False):
        return ChunkCheck(False, "schema differs"), None
    if table.num_rows != stop - start:
        return ChunkCheck(False, f"{table.num_rows} rows, expected {stop - start}"), None
    if "seek_id" not in table.column_names:
        return ChunkCheck(False, "has no seek_id column"), None
    ids = table.column("seek_id").to_numpy()
    if not np.array_equal(ids, np.arange(start, stop, dtype=np.uint64)) or ids.dtype != np.uint64:
        return ChunkCheck(False, "seek ids differ from the chunk's range"), None
    stored = chunk_digest(table.schema)
    if stored is None:
        return ChunkCheck(False, "without a checksum"), None
    actual = content_digest(table)
    if actual != stored:
        return ChunkCheck(False, "corrupt (its content does not match its SHA-256 checksum)"), None
    if expected is not None and stored != expected:
        return ChunkCheck(False, "changed (its checksum differs from the one the manifest recorded)"), None
    bad = _status_problem(table)
    if bad:
        return ChunkCheck(False, bad), None
    return ChunkCheck(True, sha256=actual), table


def _status_problem(table: Any) -> str:
    """Why a chunk's ``status`` column is not :class:`~vsme.simulate.status.SeekStatus`
    codes of that declared meaning (empty if it is, or if the chunk has no such column)."""
    if "status" not in table.column_names:
        return ""
    where = "column 'status'"
    try:
        check_status_metadata(table.schema.field("status").metadata, where)
        check_status(table.column("status").to_numpy(), where)
    except ConfigError as exc:
        return f"invalid ({exc})"
    return ""


# ---------------------------------------------------------------- identity and manifest
def campaign_identity(config: dict[str, Any], seed: int, version: str, controller: str = "python") -> dict[str, Any]:
    """What a campaign's rows depend on: simulated config sections, seed, vsme version,
    and the controller in the loop when it is not the Python kernel (so the identity of
    a Python campaign is what it always was)."""
    sim = {s: v for s, v in sorted(config.items()) if s not in NON_SIM_SECTIONS}
    out: dict[str, Any] = {"config": sim, "seed": int(seed), "vsme_version": version}
    if controller != "python":
        out["controller"] = controller
    return out


def fingerprint(identity: dict[str, Any]) -> str:
    """SHA-256 of the canonical JSON of :func:`campaign_identity`."""
    blob = json.dumps(identity, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(blob.encode()).hexdigest()


def describe_mismatch(stored: dict[str, Any], new: dict[str, Any], limit: int = 4) -> str:
    """``'seed: stored 1, now 2; vsm.gamma: stored 0.5, now 0.7'`` (first ``limit`` items)."""
    diffs: list[str] = []
    for key in ("seed", "vsme_version", "controller"):
        if stored.get(key) != new.get(key):
            diffs.append(f"{key}: stored {stored.get(key)!r}, now {new.get(key)!r}")
    sc, nc = stored.get("config", {}), new.get("config", {})
    for sec in sorted(set(sc) | set(nc)):
        a, b = sc.get(sec, {}), nc.get(sec, {})
        for k in sorted(set(a) | set(b)):
            if a.get(k, "<unset>") != b.get(k, "<unset>"):
                diffs.append(f"{sec}.{k}: stored {a.get(k, '<unset>')!r}, now {b.get(k, '<unset>')!r}")
    if not diffs:
        return "fingerprint differs"
    more = f" (and {len(diffs) - limit} more)" if len(diffs) > limit else ""
    return "; ".join(diffs[:limit]) + more


def read_manifest(out: Path) -> dict[str, Any] | None:
    """The manifest of ``out`` as JSON (``None`` if there is none), its format checked.

    The fields are checked by :func:`vsme.campaign.manifest.load_manifest`; this only
    reads the file.
    """
    p = out / MANIFEST
    if not p.exists():
        return None
    try:
        with open(p, "rb") as fh:
            raw = fh.read(MAX_MANIFEST_BYTES + 1)
    except OSError as exc:
        raise ConfigError("--out", f"cannot read {show_path(p)} ({describe_os_error(exc)})") from None
    if len(raw) > MAX_MANIFEST_BYTES:  # (outside the decoding's try: a ConfigError is a ValueError)
        raise ConfigError("--out", f"{show_path(p)} is larger than {MAX_MANIFEST_BYTES} bytes: not a manifest")
    try:
        m = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError) as exc:
        why = "nested too deeply" if isinstance(exc, RecursionError) else clip(str(exc), 80)
        raise ConfigError("--out", f"{show_path(p)} is not a readable campaign manifest ({why})") from None
    if not isinstance(m, dict) or "format" not in m:
        raise ConfigError("--out", f"{show_path(p)} is not a vsme campaign manifest")
    if m["format"] != FORMAT:
        old = isinstance(m["format"], int) and not isinstance(m["format"], bool) and 0 < m["format"] < FORMAT
        raise ConfigError("--out", f"{show_path(p)} has manifest format {shorten(m['format'])}, this vsme reads "
                                   f"format {FORMAT}" + ("; it was written by an older vsme whose chunks carry no "
                                                         "checksums: start a new campaign" if old else ""))
    return m
