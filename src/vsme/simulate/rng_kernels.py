"""numba versions of :mod:`vsme.simulate.rng` (bit-identical; ``tests/test_rng.py``).

The floating-point part of a normal pair (``log``, ``sqrt``, ``sincos``) is lane-generic
(:mod:`vsme._simd`): the scalar engine runs it on floats, the lane engine on a block's
lanes at once (:func:`normal_pairs_lanes`), each operation one packed instruction, the
same operations in the same order, so both get the same bits.
"""

from __future__ import annotations

import numba
import numpy as np

from .. import _jit as _numba_setup  # noqa: F401  (the cache directory, before any njit(cache=True))
from .._simd import LANES, bits_from_f64, f64_from_bits, lane_floor, lane_get, lane_put, lane_sqrt, where
from .rng import (
    C1,
    C2,
    C3,
    C4,
    C5,
    C6,
    HALF_ULP1,
    LG1,
    LG2,
    LG3,
    LG4,
    LG5,
    LG6,
    LG7,
    LN2_HI,
    LN2_LO,
    PIO2,
    S1,
    S2,
    S3,
    S4,
    S5,
    S6,
    SQRT2,
    TWO52,
)

__all__ = ["key_nb", "uniform_nb", "normal_nb", "normal_pair_nb", "log_nb", "sincos2pi_nb", "normal_pairs_lanes"]

_G = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_ONE_BITS = np.uint64(0x3FF0000000000000)
_MANT_MASK = np.uint64(0x000FFFFFFFFFFFFF)
_TWO52_BITS = np.uint64(0x4330000000000000)


@numba.njit(cache=True, inline="always")
def _mix(z):  # pragma: no cover - compiled
    z = (z ^ (z >> np.uint64(30))) * _M1
    z = (z ^ (z >> np.uint64(27))) * _M2
    return z ^ (z >> np.uint64(31))


@numba.njit(cache=True)
def key_nb(seed, seek_id, stream):  # pragma: no cover - compiled
    k = _mix(np.uint64(seed) * _G + np.uint64(0x632BE59BD9B4E019))
    k = _mix(k ^ (np.uint64(seek_id) * _G + np.uint64(1)))
    return _mix(k ^ (np.uint64(stream + 1) * _M2))


@numba.njit(cache=True, inline="always")
def uniform_nb(key, counter):  # pragma: no cover - compiled
    b = _mix(key + (np.uint64(counter) + np.uint64(1)) * _G)
    return (f64_from_bits((b >> np.uint64(12)) | _ONE_BITS) - 1.0) + HALF_ULP1


@numba.njit(cache=True, inline="always")
def _split(u):  # pragma: no cover - compiled
    """``u = 2**e m``: the mantissa ``m`` in [1, 2) and the exponent ``e`` (a float) of a
    positive normal double (bit moves; exact)."""
    bits = bits_from_f64(u)
    m = f64_from_bits((bits & _MANT_MASK) | _ONE_BITS)
    e = (f64_from_bits(_TWO52_BITS | (bits >> np.uint64(52))) - TWO52) - 1023.0
    return m, e


@numba.njit(cache=True, inline="always")
def _log_split(m, e):  # pragma: no cover - compiled
    """``log(2**e m)`` from the split of :func:`_split`; lane-generic (floats or lanes)."""
    big = m > SQRT2
    m = where(big, m * 0.5, m)
    k = e + where(big, 1.0, 0.0)
    f = m - 1.0
    hfsq = 0.5 * f * f
    s = f / (2.0 + f)
    z = s * s
    w = z * z
    t1 = w * (LG2 + w * (LG4 + w * LG6))
    t2 = z * (LG1 + w * (LG3 + w * (LG5 + w * LG7)))
    R = t2 + t1
    return k * LN2_HI - ((hfsq - (s * (hfsq + R) + k * LN2_LO)) - f)


@numba.njit(cache=True, inline="always")
def log_nb(u):  # pragma: no cover - compiled
    """vsme's ``log`` of a positive normal double (:func:`vsme.simulate.rng.log_np`)."""
    m, e = _split(u)
    return _log_split(m, e)


@numba.njit(cache=True, inline="always")
def sincos2pi_nb(u):  # pragma: no cover - compiled
    """vsme's ``(cos 2 pi u, sin 2 pi u)`` (:func:`vsme.simulate.rng.sincos2pi_np`);
    lane-generic (floats or lanes)."""
    t = 4.0 * u
    n = lane_floor(t + 0.5)
    x = (t - n) * PIO2
    z = x * x
    sn = x + (z * x) * (S1 + z * (S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)))))
    r = z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6)))))
    hz = 0.5 * z
    w = 1.0 - hz
    cs = w + (((1.0 - w) - hz) + z * r)
    odd = (n == 1.0) | (n == 3.0)
    a = where(odd, sn, cs)
    b = where(odd, cs, sn)
    c = where((n == 1.0) | (n == 2.0), -a, a)
    s = where((n == 2.0) | (n == 3.0), -b, b)
    return c, s


@numba.njit(cache=True, inline="always")
def _box_muller(m, e, u2):  # pragma: no cover - compiled
    """The pair ``sqrt(-2 log u1) (cos 2 pi u2, sin 2 pi u2)`` from the split of ``u1``;
    lane-generic."""
    rad = lane_sqrt(-2.0 * _log_split(m, e))
    cs, sn = sincos2pi_nb(u2)
    return rad * cs, rad * sn


@numba.njit(cache=True, inline="always")
def normal_pair_nb(key, pair):  # pragma: no cover - compiled
    """The two normals of pair ``pair``: counters ``2 pair`` (cos) and ``2 pair + 1`` (sin)."""
    c = np.uint64(pair) * np.uint64(2)
    m, e = _split(uniform_nb(key, c))
    return _box_muller(m, e, uniform_nb(key, c + np.uint64(1)))


@numba.njit(cache=True)
def normal_nb(key, counter):  # pragma: no cover - compiled
    """Standard normal number ``counter`` (same values as :func:`vsme.simulate.rng.normal_np`)."""
    z0, z1 = normal_pair_nb(key, np.uint64(counter) >> np.uint64(1))
    if (np.uint64(counter) & np.uint64(1)) == np.uint64(0):
        return z0
    return z1


@numba.njit(cache=True, inline="always")
def normal_pairs_lanes(keys, pairs, W, out, row_cos, row_sin):  # pragma: no cover - compiled
    """Pair ``pairs[l]`` of key ``keys[l]`` for every lane ``l`` of a block at once: the
    cosines into row ``row_cos`` of the lane block ``out``, the sines into row ``row_sin``.

    The integer part (the two hashes, the split of ``u1``) runs lane by lane into the
    scratch block ``W`` (3, LANES); the floating-point part (``log``, ``sqrt``, ``sincos``)
    runs on whole rows in SIMD registers, the operations of :func:`normal_pair_nb` in the
    same order, so each lane gets its bits."""
    for lane in range(LANES):
        c = np.uint64(pairs[lane]) * np.uint64(2)
        m, e = _split(uniform_nb(keys[lane], c))
        W[0, lane] = m
        W[1, lane] = e
        W[2, lane] = uniform_nb(keys[lane], c + np.uint64(1))
    z0, z1 = _box_muller(lane_get(W, 0), lane_get(W, 1), lane_get(W, 2))
    lane_put(out, row_cos, z0)
    lane_put(out, row_sin, z1)
