"""The counter-based normal generator (:mod:`vsme.simulate.rng`): one definition, the
same bits in NumPy, in the scalar kernel and in the lane kernel, and its documented
accuracy.

References: the accuracy bounds are :data:`vsme.simulate.rng.NORMAL_ACCURACY`, checked
against NumPy's ``log`` (libm, within 0.5-1 ulp of the true value) and against ``cos``/
``sin`` in extended precision (x87 80-bit long double, with pi to 36 digits). The moments
of a standard normal are 0, 1, 0, 3 (mean, variance, skewness, kurtosis); the tolerances
are 6 standard errors of the estimates at n = 2**20.
"""

from __future__ import annotations

import numba
import numpy as np
import pytest

from vsme._simd import LANES
from vsme.simulate import rng
from vsme.simulate.rng_kernels import key_nb, log_nb, normal_pair_nb, normal_pairs_lanes, sincos2pi_nb, uniform_nb

N = 1 << 20


@numba.njit
def _pairs_scalar(key, n):  # the scalar engine's draw, one pair after the other
    a = np.empty(n)
    b = np.empty(n)
    for p in range(n):
        a[p], b[p] = normal_pair_nb(key, p)
    return a, b


@numba.njit
def _pairs_lanes(keys, pairs):  # the lane engine's draw: every lane its own key and pair
    W = np.zeros((3, LANES))
    out = np.zeros((2, LANES))
    normal_pairs_lanes(keys, pairs, W, out, 0, 1)
    return out


@numba.njit
def _scalar_functions(u):
    lg = np.empty(u.size)
    c = np.empty(u.size)
    s = np.empty(u.size)
    for i in range(u.size):
        lg[i] = log_nb(u[i])
        c[i], s[i] = sincos2pi_nb(u[i])
    return lg, c, s


@pytest.fixture(scope="module")
def uniforms() -> np.ndarray:
    u = rng.uniform_np(rng.seek_key(7, 3, rng.STREAM_NOISE), np.arange(N, dtype=np.uint64))
    edges = np.array([2.0**-53, 3 * 2.0**-53, 0.125, 0.25 - 2.0**-53, 0.25, 0.375, 0.5, 0.625 + 2.0**-53, 0.75,
                      0.875, 1 - 2.0**-53, np.sqrt(0.5), np.nextafter(np.sqrt(0.5), 1), np.nextafter(np.sqrt(0.5), 0)])
    return np.concatenate([u, edges])


def test_uniform_is_exact_odd_multiple_of_2_pow_minus_53():
    key = rng.seek_key(1, 2, 0)
    u = rng.uniform_np(key, np.arange(4096, dtype=np.uint64))
    m = u * 2.0**53  # exact: u = (2 m + 1) 2**-53
    assert np.all(m == np.floor(m)) and np.all(m % 2 == 1)
    assert np.all((u > 0) & (u < 1))
    bits = rng._bits_np(key, np.arange(4096, dtype=np.uint64))
    np.testing.assert_array_equal(m, 2.0 * (bits >> np.uint64(12)).astype(np.float64) + 1.0)
    np.testing.assert_array_equal(u[:64], [uniform_nb(np.uint64(key), i) for i in range(64)])


def test_log_within_one_ulp(uniforms):
    ref = np.log(uniforms)
    err = np.abs(rng.log_np(uniforms) - ref) / np.spacing(np.abs(ref))
    assert err.max() <= rng.NORMAL_ACCURACY["log_ulp"], err.max()
    assert rng.log_np(np.array(0.5)) == np.log(0.5) and rng.log_np(np.array(1.0)) == 0.0


@pytest.mark.skipif(np.finfo(np.longdouble).eps > 1e-18, reason="needs an extended-precision long double")
def test_sincos_within_documented_bound(uniforms):
    pi = np.longdouble("3.14159265358979323846264338327950288")
    a = 2 * pi * uniforms.astype(np.longdouble)
    c, s = rng.sincos2pi_np(uniforms)
    bound = rng.NORMAL_ACCURACY["sincos_abs"]
    assert float(np.max(np.abs(c - np.cos(a)))) <= bound
    assert float(np.max(np.abs(s - np.sin(a)))) <= bound
    assert np.all(c * c + s * s <= 1 + 4e-16) and np.all(c * c + s * s >= 1 - 4e-16)


def test_numpy_scalar_kernel_and_lanes_give_the_same_bits(uniforms):
    lg, c, s = _scalar_functions(uniforms)
    cn, sn = rng.sincos2pi_np(uniforms)
    np.testing.assert_array_equal(lg, rng.log_np(uniforms))
    np.testing.assert_array_equal(c, cn)
    np.testing.assert_array_equal(s, sn)
    key = rng.seek_key(11, 5, rng.STREAM_NOISE)
    z0, z1 = _pairs_scalar(np.uint64(key), N)
    n0, n1 = rng.normal_pair_np(key, np.arange(N))
    np.testing.assert_array_equal(z0, n0)
    np.testing.assert_array_equal(z1, n1)
    np.testing.assert_array_equal(rng.normal_np(key, np.arange(8)), np.ravel(np.column_stack([n0[:4], n1[:4]])))
    # lanes: each lane another seek and another pair, as lanes refilled at different times
    ids = np.arange(LANES) * 977 + 3
    keys = np.array([key_nb(11, int(i), 0) for i in ids], dtype=np.uint64)
    pairs = (np.arange(LANES, dtype=np.int64) * 12345) % 700001
    out = _pairs_lanes(keys, pairs)
    for lane in range(LANES):
        w0, w1 = rng.normal_pair_np(rng.seek_key(11, int(ids[lane]), 0), int(pairs[lane]))
        assert out[0, lane] == w0 and out[1, lane] == w1


def test_moments_and_independence():
    z0, z1 = rng.normal_pair_np(rng.seek_key(3, 9, 0), np.arange(N))
    for z in (z0, z1):
        se = 1 / np.sqrt(N)
        assert abs(z.mean()) < 6 * se
        assert abs(z.var() - 1) < 6 * np.sqrt(2) * se
        assert abs(np.mean(z**3)) < 6 * np.sqrt(15) * se
        assert abs(np.mean(z**4) - 3) < 6 * np.sqrt(96) * se
    assert abs(np.corrcoef(z0, z1)[0, 1]) < 6 / np.sqrt(N)
    assert abs(np.corrcoef(z0[1:], z0[:-1])[0, 1]) < 6 / np.sqrt(N)
    # tails: P(|z| > 4) = 6.334e-5 (normal distribution); counts within 6 sigma of Poisson
    n4 = np.sum(np.abs(np.concatenate([z0, z1])) > 4)
    lam = 6.334e-5 * 2 * N
    assert abs(n4 - lam) < 6 * np.sqrt(lam)


def test_the_streams_of_two_seeks_differ():
    a = rng.normal_np(rng.seek_key(0, 0, 0), np.arange(64))
    b = rng.normal_np(rng.seek_key(0, 1, 0), np.arange(64))
    c = rng.normal_np(rng.seek_key(1, 0, 0), np.arange(64))
    assert not np.any(a == b) and not np.any(a == c)
