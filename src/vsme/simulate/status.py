"""The engine's per-seek status: :class:`SeekStatus`, its codes for the kernels, and checks.

Every seek the engines simulate ends with one status (the ``status`` metric of
:func:`vsme.simulate.seeks.simulate_seeks`, the ``status`` column of a campaign's chunks):
a member of :class:`SeekStatus`. The numba kernels cannot use the enum: they take the
plain integers :data:`STATUS_OK`, :data:`STATUS_SATURATED`, :data:`STATUS_DIVERGED` and
:data:`STATUS_UNSETTLED` (compile-time constants; the lane engine, which holds every
per-seek value as a float64 row, compares with ``float(STATUS_...)``).

Status codes read from elsewhere (a chunk file) are checked, never clipped:
:func:`check_status` raises an error naming the column and the first bad value, and
:func:`check_status_metadata` checks the meaning a chunk's ``status`` column declares
(:data:`STATUS_FIELD_METADATA`, the Parquet field metadata campaigns write).

This module does not load numba.

Examples
--------
>>> from vsme.simulate.status import SeekStatus, count_status, describe
>>> SeekStatus(3).label, int(SeekStatus.DIVERGED)
('unsettled', 2)
>>> count_status([0, 0, 1, 3], "status")
{'ok': 2, 'saturated': 1, 'diverged': 0, 'unsettled': 1}
>>> describe(1)
'saturated: the DAC clipped at some update, the seek then settled'
"""

from __future__ import annotations

import enum
from collections.abc import Mapping

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._errors import ConfigError, ParameterError

__all__ = [
    "SeekStatus",
    "STATUS_OK",
    "STATUS_SATURATED",
    "STATUS_DIVERGED",
    "STATUS_UNSETTLED",
    "STATUS_NAMES",
    "STATUS_VALUES",
    "STATUS_DTYPE",
    "STATUS_FIELD_METADATA",
    "describe",
    "check_status",
    "count_status",
    "check_status_metadata",
]


class SeekStatus(enum.IntEnum):
    """How a simulated seek ended (the engine's ``status`` metric).

    The engine starts every seek at :attr:`OK` and updates the status as it goes: at
    every control update a clipped DAC output makes an ``OK`` seek :attr:`SATURATED`,
    and a divergence makes any seek :attr:`DIVERGED` and stops it; at the end of the
    record a seek that did not diverge and is not settled becomes :attr:`UNSETTLED`.
    When several apply, the priority is ``DIVERGED > UNSETTLED > SATURATED > OK``.

    The status does not include the seek-failure (off-track) test of the paper's
    Sec. 3.2: that is the separate ``off_track`` metric (a diverged seek always counts
    off-track; an ``OK`` or ``SATURATED`` seek may fail the test too).

    The names, lower case (:attr:`label`, :data:`STATUS_NAMES`), are the keys of the
    status counts of campaign summaries and experiments.
    """

    #: Settled (inside the ``[seek] settle_window_tracks`` window from the settle time to
    #: the end of the record, for at least ``settle_hold_s``), the DAC never clipped.
    OK = 0
    #: The DAC output clipped at some control update (the controller reported its
    #: saturation), and the seek then settled and did not diverge.
    SATURATED = 1
    #: Stopped at the update where the controller's output was not finite, or the head's
    #: error passed ``[seek] diverge_tracks`` beyond the seek distance (or was not
    #: finite): settle time ``inf``, counted off-track. Takes precedence over every other.
    DIVERGED = 2
    #: Did not diverge but is not settled at the end of the record (never inside the
    #: settle window for the hold time, or left it after settling); takes precedence
    #: over :attr:`SATURATED`.
    UNSETTLED = 3

    @property
    def label(self) -> str:
        """The lower-case name (``ok``, ``saturated``, ``diverged``, ``unsettled``)."""
        return self.name.lower()


#: ``int(SeekStatus.OK)``, for the numba kernels (a compile-time constant).
STATUS_OK = int(SeekStatus.OK)
#: ``int(SeekStatus.SATURATED)``, for the numba kernels.
STATUS_SATURATED = int(SeekStatus.SATURATED)
#: ``int(SeekStatus.DIVERGED)``, for the numba kernels.
STATUS_DIVERGED = int(SeekStatus.DIVERGED)
#: ``int(SeekStatus.UNSETTLED)``, for the numba kernels.
STATUS_UNSETTLED = int(SeekStatus.UNSETTLED)
#: Code -> lower-case name, in code order (the keys of the status counts in reports).
STATUS_NAMES: dict[int, str] = {int(s): s.label for s in SeekStatus}
#: The mapping in one string, as the Parquet field metadata states it.
STATUS_VALUES = ",".join(f"{code}={name}" for code, name in STATUS_NAMES.items())
#: NumPy type of status arrays (the ``status`` metric, the ``status`` column of chunks).
STATUS_DTYPE = np.dtype(np.int8)
#: Field metadata of the ``status`` column of a campaign chunk: its type and mapping.
STATUS_FIELD_METADATA: dict[bytes, bytes] = {b"vsme.enum": b"vsme.SeekStatus",
                                             b"vsme.values": STATUS_VALUES.encode()}

_CODES = np.array(sorted(STATUS_NAMES), dtype=np.int64)
_MEANING = {
    SeekStatus.OK: "settled, the DAC never clipped",
    SeekStatus.SATURATED: "the DAC clipped at some update, the seek then settled",
    SeekStatus.DIVERGED: "stopped, the error beyond [seek] diverge_tracks (or not finite)",
    SeekStatus.UNSETTLED: "not in the settle window (for the hold time) at the end of the record",
}


def describe(status: int) -> str:
    """``'name: meaning'`` of a status code, in words for reports.

    Raises
    ------
    ParameterError
        ``status`` is not a member of :class:`SeekStatus`.
    """
    try:
        s = SeekStatus(status)
    except (ValueError, TypeError):
        raise ParameterError("status", f"{status!r} is not a vsme.SeekStatus ({STATUS_VALUES})") from None
    return f"{s.label}: {_MEANING[s]}"


def check_status(values: ArrayLike, where: str) -> NDArray[np.int8]:
    """Status codes checked to be members of :class:`SeekStatus` (never clipped).

    Parameters
    ----------
    values : array_like of int or float
        Status codes (integers, or floats holding whole numbers: the lane engine's rows).
    where : str
        What holds them (a column, a file), named in the error.

    Returns
    -------
    ndarray of int8
        The codes, same shape (:data:`STATUS_DTYPE`).

    Raises
    ------
    ConfigError
        Named ``where``: a value that is not a member (``4``, ``-1``, ``2.5``, NaN), or
        values that are not numbers; the message gives the first one, its row and the
        count of bad values.

    Examples
    --------
    >>> check_status([0, 3.0], "status").tolist()
    [0, 3]
    >>> check_status([0, 7], "column 'status'")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    vsme._errors.ConfigError: column 'status': 7 at row 1 is not a vsme.SeekStatus (0=ok,...); 1 value(s) out of 2
    """
    a = np.asarray(values)
    if a.dtype.kind not in "iuf":
        raise ConfigError(where, f"holds {a.dtype} values, not vsme.SeekStatus codes ({STATUS_VALUES})")
    flat = a.ravel()
    bad = ~np.isin(flat, _CODES)
    if bad.any():
        i = int(np.argmax(bad))
        raise ConfigError(where, f"{flat[i].item()!r} at row {i} is not a vsme.SeekStatus ({STATUS_VALUES}); "
                                 f"{int(bad.sum())} value(s) out of {flat.size}")
    return flat.astype(STATUS_DTYPE).reshape(a.shape)


def count_status(values: ArrayLike, where: str) -> dict[str, int]:
    """Seeks of each status, ``{name: count}`` in code order (every member, zeros too);
    the values are checked first (:func:`check_status`, which raises naming ``where``)."""
    codes = check_status(values, where).ravel()
    counts = np.bincount(codes.astype(np.int64), minlength=len(STATUS_NAMES))
    return {name: int(counts[code]) for code, name in STATUS_NAMES.items()}


def check_status_metadata(metadata: Mapping[bytes, bytes] | None, where: str) -> bool:
    """Check the meaning a status column declares in its (Parquet field) metadata.

    Parameters
    ----------
    metadata : mapping of bytes to bytes, or None
        The field's metadata (pyarrow's ``Field.metadata``).
    where : str
        What holds the column (named in the error).

    Returns
    -------
    bool
        True: it declares :data:`STATUS_FIELD_METADATA`; False: it declares nothing
        (chunks written before the field carried its meaning), accepted.

    Raises
    ------
    ConfigError
        Named ``where``: the metadata declares another type or another mapping.
    """
    md = metadata or {}
    declared = {k: md[k] for k in STATUS_FIELD_METADATA if k in md}
    if not declared:
        return False
    differ = [k for k, v in STATUS_FIELD_METADATA.items() if declared.get(k) != v]
    if differ:
        got = ", ".join(f"{k.decode()}={declared[k].decode(errors='replace')[:80]!r}" if k in declared
                        else f"no {k.decode()}" for k in differ)
        raise ConfigError(where, f"declares {got}, this vsme reads vsme.SeekStatus {STATUS_VALUES}")
    return True
