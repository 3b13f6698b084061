"""The batch of seeks the engines simulate: :class:`SeekSpec`, its arrays validated once.

It sits below both engines (:mod:`vsme.simulate.kernel`, :mod:`vsme.simulate.lanes`), which
read its arrays, and below the public API :mod:`vsme.simulate.seeks`, which re-exports it.

>>> from vsme.simulate.spec import SeekSpec
>>> s = SeekSpec.uniform(8.0, n=3, first_id=10)
>>> s.size, s.seek_id.tolist(), s.take(slice(1, None)).seek_id.tolist()
(3, [10, 11, 12], [11, 12])
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._errors import ParameterError
from .._validate import as_float, as_int

__all__ = ["SeekSpec"]

Array = NDArray[np.float64]


@dataclass(frozen=True, eq=False, init=False)
class SeekSpec:
    """A batch of seeks, one entry per seek (all arrays of length B).

    Parameters are array-like or scalars (broadcast to the batch); they are
    normalised once here, and a bad one raises :class:`~vsme.ParameterError` naming it.

    Attributes
    ----------
    distance_tracks : ndarray, shape (B,)
        Signed seek distance (tracks); negative is a backward seek.
    gain_factor : ndarray, shape (B,)
        Actual / nominal VCM gain of the simulated drive, > 0.
    friction_scale : ndarray, shape (B,)
        Multiplier of the drive's friction scale (1: as configured), >= 0.
    disturbance_level : ndarray, shape (B,)
        Multiplier of PES and torque noise (1: as configured), >= 0.
    seek_id : ndarray of uint64, shape (B,)
        Identity for the counter-based random numbers.
    duration_s : ndarray, shape (B,), or None
        Simulated time per seek (s); default reference time + ``post_seek_s``.
    """

    distance_tracks: Array
    gain_factor: Array
    friction_scale: Array
    disturbance_level: Array
    seek_id: NDArray[np.uint64]
    duration_s: Array | None

    def __init__(self, distance_tracks: ArrayLike, gain_factor: ArrayLike, friction_scale: ArrayLike,
                 disturbance_level: ArrayLike, seek_id: ArrayLike, duration_s: ArrayLike | None = None) -> None:
        d = np.atleast_1d(np.asarray(distance_tracks, dtype=float)).ravel()
        B = d.size
        if B == 0:
            raise ParameterError("distance_tracks", "need at least one seek")
        if not np.all(np.isfinite(d)):
            raise ParameterError("distance_tracks", "must be finite")

        def col(v: ArrayLike, name: str, lowest: float, open_: bool) -> Array:
            try:
                a = np.broadcast_to(np.asarray(v, dtype=float), (B,)).copy()
            except (TypeError, ValueError):
                raise ParameterError(name, f"expected a number or {B} numbers") from None
            if not np.all(np.isfinite(a)):
                raise ParameterError(name, "must be finite")
            bad = (a <= lowest) if open_ else (a < lowest)
            if np.any(bad):
                raise ParameterError(name, f"must be {'>' if open_ else '>='} {lowest:g}, got {a[bad][0]:g}")
            return a

        set_ = object.__setattr__
        set_(self, "distance_tracks", d)
        set_(self, "gain_factor", col(gain_factor, "gain_factor", 0.0, True))
        set_(self, "friction_scale", col(friction_scale, "friction_scale", 0.0, False))
        set_(self, "disturbance_level", col(disturbance_level, "disturbance_level", 0.0, False))
        sid = np.broadcast_to(np.asarray(seek_id), (B,))
        if sid.dtype.kind not in "ui" or np.any(sid < 0):
            raise ParameterError("seek_id", "must be non-negative integers")
        set_(self, "seek_id", sid.astype(np.uint64).copy())
        set_(self, "duration_s", None if duration_s is None else col(duration_s, "duration_s", 0.0, True))

    @property
    def size(self) -> int:
        """Number of seeks."""
        return int(self.distance_tracks.size)

    @classmethod
    def uniform(cls, distance_tracks: float, n: int = 1, *, gain_factor: float = 1.0, friction_scale: float = 1.0,
                disturbance_level: float = 1.0, first_id: int = 0, duration_s: float | None = None) -> SeekSpec:
        """``n`` identical seeks with ids ``first_id .. first_id + n - 1`` (different noise)."""
        n = as_int(n, "n", lo=1)
        return cls(
            np.full(n, as_float(distance_tracks, "distance_tracks")),
            gain_factor,
            friction_scale,
            disturbance_level,
            np.arange(first_id, first_id + n, dtype=np.uint64),
            None if duration_s is None else np.full(n, duration_s),
        )

    def take(self, idx: Any) -> SeekSpec:
        """A sub-batch (index array or slice)."""
        return SeekSpec(self.distance_tracks[idx], self.gain_factor[idx], self.friction_scale[idx],
                        self.disturbance_level[idx], self.seek_id[idx],
                        None if self.duration_s is None else self.duration_s[idx])
