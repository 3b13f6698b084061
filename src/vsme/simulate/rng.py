"""Counter-based random numbers: a value depends only on ``(seed, seek_id, stream, counter)``.

So a seek gives the same result whatever the engine, the batch size, the order, the
chunking, the worker count or the lane a seek runs in. The bits are the SplitMix64
finaliser (Steele, Lea & Flood 2014) applied to a Weyl-sequence key — the construction of
SplittableRandom, whose output passes BigCrush — evaluated at an explicit counter instead
of advanced as a stream.

The normal numbers are Box-Muller pairs computed with vsme's own ``log`` and ``sincos``
(:data:`NORMAL_ACCURACY`): every operation is an IEEE add, subtract, multiply, divide,
square root, floor or a bit move, so the generator has no call into the C library and
gives the same bits everywhere: in the numba kernels of both seek engines (where the
lane engine draws a block's noise in SIMD registers, all lanes at once), and in the NumPy
functions of this module, used by the disturbance generator and the reference
simulations of the tests. ``tests/test_rng.py`` checks the equality and the accuracy.

* uniform number ``c``: 52 bits of ``bits(c)`` placed in ``[1, 2)`` by the exponent of
  1.0, minus 1, plus ``2**-53``; so ``u = (2 m + 1) 2**-53`` with ``m`` the 52 bits, every
  step exact: never 0, never 1, symmetric about 1/2;
* normal pair ``p``: uniforms ``u1 = uniform(2 p)``, ``u2 = uniform(2 p + 1)``,
  ``sqrt(-2 log u1) (cos 2 pi u2, sin 2 pi u2)``; normal number ``c`` is the cosine of pair
  ``c // 2`` for even ``c``, the sine for odd ``c``;
* ``log`` (fdlibm's ``e_log.c`` reduction and minimax coefficients): ``u = 2**k m``,
  ``m`` in ``[sqrt(2)/2, sqrt(2))``, ``log(1 + f)`` by ``s = f / (2 + f)``;
* ``sincos`` of ``2 pi u``: the quadrant from ``4 u`` exactly (``u`` is dyadic, so the
  reduced argument carries no rounding error before the one product by ``pi/2``), then
  fdlibm's ``k_sin.c``/``k_cos.c`` minimax polynomials on ``[-pi/4, pi/4]``.

Streams of a seek: 0 its noise (frame ``k`` takes normal pair ``k``: the cosine is the PES
noise, the sine the torque noise of the frame), 1 unused (it held the torque noise when
the PES and torque noise were drawn from two streams, before 0.9), 2.. the per-seek
parameter draws of campaigns.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["GOLDEN", "seek_key", "uniform_np", "normal_np", "normal_pair_np", "log_np", "sincos2pi_np",
           "STREAM_NOISE", "STREAM_PARAMS", "NORMAL_ACCURACY"]

#: The golden-ratio increment of the Weyl sequence (SplitMix64).
GOLDEN = np.uint64(0x9E3779B97F4A7C15)
M1 = np.uint64(0xBF58476D1CE4E5B9)
M2 = np.uint64(0x94D049BB133111EB)
#: Stream of a seek's noise: frame ``k`` takes normal pair ``k`` (cosine: PES, sine: torque).
STREAM_NOISE = 0
#: First stream of the per-seek parameter draws (campaign populations add their index).
STREAM_PARAMS = 2
#: Measured accuracy of the generator's own functions against correctly rounded values
#: (``tests/test_rng.py`` checks these bounds on 2**20 uniforms and at the ends of the range):
#: ``log``: within 1 ulp; ``cos``/``sin`` of ``2 pi u``: within 2e-16 absolute.
NORMAL_ACCURACY = {"log_ulp": 1.0, "sincos_abs": 2e-16}

# the bit patterns and constants shared with rng_kernels (the same literals there)
ONE_BITS = np.uint64(0x3FF0000000000000)
MANT_MASK = np.uint64(0x000FFFFFFFFFFFFF)
TWO52_BITS = np.uint64(0x4330000000000000)
TWO52 = 4503599627370496.0
HALF_ULP1 = 1.1102230246251565e-16  # 2**-53
SQRT2 = 1.4142135623730951
LN2_HI = 6.93147180369123816490e-01  # fdlibm e_log.c
LN2_LO = 1.90821492927058770002e-10
LG1 = 6.666666666666735130e-01
LG2 = 3.999999999940941908e-01
LG3 = 2.857142874366239149e-01
LG4 = 2.222219843214978396e-01
LG5 = 1.818357216161805012e-01
LG6 = 1.531383769920937332e-01
LG7 = 1.479819860511658591e-01
PIO2 = 1.5707963267948966
S1 = -1.66666666666666324348e-01  # fdlibm k_sin.c
S2 = 8.33333333332248946124e-03
S3 = -1.98412698298579493134e-04
S4 = 2.75573137070700676789e-06
S5 = -2.50507602534068634195e-08
S6 = 1.58969099521155010221e-10
C1 = 4.16666666666666019037e-02  # fdlibm k_cos.c
C2 = -1.38888888888741095749e-03
C3 = 2.48015872894767294178e-05
C4 = -2.75573143513906633035e-07
C5 = 2.08757232129817482790e-09
C6 = -1.13596475577881948265e-11


def _mix_np(z: NDArray[np.uint64]) -> NDArray[np.uint64]:
    with np.errstate(over="ignore"):
        z = (z ^ (z >> np.uint64(30))) * M1
        z = (z ^ (z >> np.uint64(27))) * M2
        return z ^ (z >> np.uint64(31))


def seek_key(seed: int, seek_id: NDArray[np.integer] | int, stream: int) -> NDArray[np.uint64]:
    """64-bit key of one (seed, seek, stream) triple."""
    sid = np.asarray(seek_id, dtype=np.uint64)
    with np.errstate(over="ignore"):
        k = _mix_np(np.asarray(np.uint64(seed) * GOLDEN + np.uint64(0x632BE59BD9B4E019)))
        k = _mix_np(k ^ (sid * GOLDEN + np.uint64(1)))
        return _mix_np(k ^ (np.uint64(stream + 1) * M2))


def _bits_np(key: NDArray[np.uint64], counter: NDArray[np.integer] | int) -> NDArray[np.uint64]:
    c = np.asarray(counter, dtype=np.uint64)
    with np.errstate(over="ignore"):
        return _mix_np(key + (c + np.uint64(1)) * GOLDEN)


def _as_f64(bits: NDArray[np.uint64]) -> NDArray[np.float64]:
    """The doubles of these bit patterns (any shape, 0-d included)."""
    b = np.asarray(bits, dtype=np.uint64)
    return np.ascontiguousarray(b).view(np.float64).reshape(b.shape)


def _as_bits(x: NDArray[np.float64]) -> NDArray[np.uint64]:
    """The bit patterns of these doubles (any shape, 0-d included)."""
    a = np.asarray(x, dtype=np.float64)
    return np.ascontiguousarray(a).view(np.uint64).reshape(a.shape)


def uniform_np(key: NDArray[np.uint64], counter: NDArray[np.integer] | int) -> NDArray[np.float64]:
    """Uniform number ``counter`` on (0, 1): ``(2 m + 1) 2**-53`` for 52 random bits ``m``,
    never exactly 0 or 1."""
    b = _bits_np(key, counter)
    return (_as_f64((b >> np.uint64(12)) | ONE_BITS) - 1.0) + HALF_ULP1


def log_np(u: NDArray[np.float64]) -> NDArray[np.float64]:
    """Natural logarithm of positive normal doubles, vsme's own (the kernels' ``log``)."""
    bits = _as_bits(u)
    m = _as_f64((bits & MANT_MASK) | ONE_BITS)
    big = m > SQRT2
    m = np.where(big, m * 0.5, m)
    e = (_as_f64(TWO52_BITS | (bits >> np.uint64(52))) - TWO52) - 1023.0
    k = e + np.where(big, 1.0, 0.0)
    f = m - 1.0
    hfsq = 0.5 * f * f
    s = f / (2.0 + f)
    z = s * s
    w = z * z
    t1 = w * (LG2 + w * (LG4 + w * LG6))
    t2 = z * (LG1 + w * (LG3 + w * (LG5 + w * LG7)))
    R = t2 + t1
    return k * LN2_HI - ((hfsq - (s * (hfsq + R) + k * LN2_LO)) - f)


def sincos2pi_np(u: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(cos 2 pi u, sin 2 pi u)`` of doubles ``u`` in [0, 1], vsme's own (the kernels')."""
    t = 4.0 * np.asarray(u, dtype=np.float64)
    n = np.floor(t + 0.5)
    x = (t - n) * PIO2
    z = x * x
    sn = x + (z * x) * (S1 + z * (S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)))))
    r = z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6)))))
    hz = 0.5 * z
    w = 1.0 - hz
    cs = w + (((1.0 - w) - hz) + z * r)
    odd = (n == 1.0) | (n == 3.0)
    a = np.where(odd, sn, cs)
    b = np.where(odd, cs, sn)
    c = np.where((n == 1.0) | (n == 2.0), -a, a)
    s = np.where((n == 2.0) | (n == 3.0), -b, b)
    return c, s


def normal_pair_np(key: NDArray[np.uint64], pair: NDArray[np.integer] | int) -> tuple[NDArray[np.float64],
                                                                                    NDArray[np.float64]]:
    """Box-Muller pair ``pair``: the normal numbers ``2 pair`` (cosine) and ``2 pair + 1`` (sine)."""
    p = np.asarray(pair, dtype=np.uint64)
    u1 = uniform_np(key, p * np.uint64(2))
    u2 = uniform_np(key, p * np.uint64(2) + np.uint64(1))
    rad = np.sqrt(-2.0 * log_np(u1))
    c, s = sincos2pi_np(u2)
    return rad * c, rad * s


def normal_np(key: NDArray[np.uint64], counter: NDArray[np.integer] | int) -> NDArray[np.float64]:
    """Standard normal number ``counter``: the cosine output of pair ``counter // 2`` for an
    even counter, the sine output for an odd one (so consecutive counters share one pair)."""
    c = np.asarray(counter, dtype=np.uint64)
    z0, z1 = normal_pair_np(key, c >> np.uint64(1))
    return np.where((c & np.uint64(1)) == 0, z0, z1)
