"""Stability and margins of a frame-rate SISO loop, robust to several crossings.

The loop ``L(z)`` is evaluated on a dense logarithmic grid from ``f_min`` to the frame
Nyquist frequency, every sign change of ``log |L|`` (gain crossings) and of
``Im L`` with ``Re L < 0`` (phase crossings) is refined to machine precision
(:func:`scipy.optimize.brentq` on the exact response), and the verdicts are:

* ``crossover_hz``: the first gain crossing from above (``|L|`` falling through 1),
  ``phase_margin_deg`` at that crossing, ``min_phase_margin_deg`` the smallest over
  every gain crossing (a resonance may touch 0 dB again); the phase margin at a
  crossing is ``180 - |angle L|`` with the angle in ``(-180, 180]``, the angle of
  ``L`` from ``-1`` (so a resonance peak crossing 0 dB far from ``-1`` has a large
  margin, one crossing near ``-1`` a small one);
* ``gain_margin_db``: over every phase crossing, the one nearest 0 dB;
  ``-20 log10 |L|`` there (negative: the gain may only fall that much);
* ``modulus_margin``: ``min |1 + L|`` over the grid, refined;
* ``stable``: every closed-loop eigenvalue strictly inside the unit circle, checked
  against the argument principle (a Nyquist count of ``1 + L`` on a circle of radius
  slightly above 1, the open-loop poles on the unit circle counted inside).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import brentq, minimize_scalar

__all__ = ["LoopMargins", "LoopResponse", "Resolvent", "state_space_response", "loop_margins", "crossing_phase_margin"]

Array = NDArray[np.float64]
CArray = NDArray[np.complex128]


class Resolvent:
    """``C (zI - A)^-1 B + D`` of one system at any ``z``, through the complex Schur form
    of ``A`` computed once (:func:`scipy.linalg.schur`, unitary, so backward stable):
    each point is a triangular solve, ``O(n^2)`` instead of a factorisation's ``O(n^3)``,
    vectorised over the points (a lifted loop of 141 states answers at 4000 points
    in a fraction of a second).

    Parameters
    ----------
    A : ndarray, shape (n, n)
    B : ndarray, shape (n, m)
    C : ndarray, shape (p, n)
    D : ndarray, shape (p, m)
    """

    def __init__(self, A: Array, B: Array, C: Array, D: Array) -> None:
        import scipy.linalg

        T, Z = scipy.linalg.schur(np.asarray(A, dtype=complex), output="complex")
        self._T = T
        self._diag = np.diag(T).copy()
        self._b = Z.conj().T @ np.asarray(B, dtype=complex)
        self._c = np.asarray(C, dtype=complex) @ Z
        self._D = np.asarray(D, dtype=complex)

    def __call__(self, z: Any) -> CArray:
        """The response at ``z`` (any shape); shape ``z.shape + (p, m)``."""
        z = np.asarray(z, dtype=complex)
        zf = z.reshape(-1)
        n, m = self._b.shape
        H = np.empty((zf.size, self._c.shape[0], m), dtype=complex)
        if zf.size <= 4:  # a point or two (a root search): one LAPACK triangular solve each
            import scipy.linalg

            for j, zj in enumerate(zf):
                x = scipy.linalg.solve_triangular(zj * np.eye(n) - self._T, self._b, check_finite=False)
                H[j] = self._c @ x + self._D
            return H.reshape(z.shape + H.shape[1:])
        X = np.empty((n, zf.size), dtype=complex)
        for k in range(m):
            b = self._b[:, k]
            for i in range(n - 1, -1, -1):  # (zI - T) x = b by back substitution, for every z at once
                X[i] = (b[i] + self._T[i, i + 1:] @ X[i + 1:]) / (zf - self._diag[i])
            H[:, :, k] = (self._c @ X).T + self._D[:, k]
        return H.reshape(z.shape + H.shape[1:])


def state_space_response(A: Array, B: Array, C: Array, D: Array, z: Any) -> CArray:
    """``C (zI - A)^-1 B + D`` at every ``z`` by a dense LU solve at each point (batched in
    blocks of at most 64 MB of matrices); shape ``z.shape + (p, m)``.

    Accurate to rounding whatever the eigenstructure of ``A`` (a Jordan block, such as
    the rigid body's double pole at ``z = 1``, perturbs a Schur form by ``sqrt(eps)``);
    :class:`Resolvent` is the fast path of the margin grids, where that does not matter.
    """
    A, B, C, D = (np.atleast_2d(np.asarray(a)) for a in (A, B, C, D))
    z = np.asarray(z, dtype=complex)
    n = A.shape[0]
    zf = z.reshape(-1)
    H = np.empty((zf.size, C.shape[0], B.shape[1]), dtype=np.complex128)
    step = max(1, (64 << 20) // (16 * max(n, 1) ** 2))
    eye = np.eye(n)
    for a in range(0, zf.size, step):
        M = zf[a:a + step].reshape(-1, 1, 1) * eye - A
        X = np.linalg.solve(M, np.broadcast_to(B, (M.shape[0],) + B.shape))
        H[a:a + step] = C @ X + D
    return H.reshape(z.shape + H.shape[1:])


@dataclass(frozen=True)
class LoopMargins:
    """Verdict on one loop (module docstring for the rules).

    Frequencies in Hz, phases in degrees, gains in dB; ``None`` where there is no
    such crossing.
    """

    stable: bool
    max_pole_magnitude: float
    crossover_hz: float | None
    phase_margin_deg: float | None
    min_phase_margin_deg: float | None
    gain_margin_db: float | None
    phase_crossover_hz: float | None
    modulus_margin: float
    crossings_hz: list[float] = field(default_factory=list)
    phase_crossings_hz: list[float] = field(default_factory=list)
    nyquist_agrees: bool = True

    def as_dict(self) -> dict[str, Any]:
        """Plain data (JSON-ready)."""
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


def crossing_phase_margin(Lc: complex) -> float:
    """``180 - |angle(L)|`` with the angle in ``(-180, 180]`` degrees: the angle of ``L``
    from ``-1`` on the unit circle at a 0 dB crossing, the phase change that would put
    the loop through ``-1`` there (0..180; stability itself is the eigenvalue test)."""
    return 180.0 - abs(math.degrees(math.atan2(Lc.imag, Lc.real)))


def loop_margins(L: Any, dt: float, closed_loop: Array, *, f_min: float = 1.0, points: int = 4000,
                 nyquist: bool = True, extra_hz: Any = None, response: Any = None) -> LoopMargins:
    """Margins of a discrete SISO loop ``L`` (``(A, B, C, D)``) with the closed-loop matrix.

    Parameters
    ----------
    L : tuple of ndarray
        ``(A, B, C, D)`` of the loop at the frame rate, negative-feedback convention
        (the closed loop is ``y = L / (1 + L) r``).
    dt : float
        Frame period (s).
    closed_loop : ndarray, shape (N, N)
        Closed-loop state matrix (its eigenvalues decide ``stable``).
    f_min : float
        Lowest frequency of the grid (Hz).
    points : int
        Grid size (log-spaced up to the Nyquist frequency ``1 / (2 dt)``).
    nyquist : bool
        Cross-check ``stable`` by the argument principle (``nyquist_agrees``).
    extra_hz : array_like, optional
        Frequencies added to the grid (Hz), e.g. dense points across lightly damped
        resonances, whose peaks are narrower than the log grid's spacing.
    response : callable, optional
        ``L`` at an array of frequencies (Hz) instead of the state space's (a loop
        known as a combination of others); ``L`` is then used only for the Nyquist
        count (pass ``nyquist=False`` when it is not the same loop).
    """
    return LoopResponse(L, dt, f_min=f_min, points=points, extra_hz=extra_hz,
                        response=response).margins(closed_loop, nyquist=nyquist)


class LoopResponse:
    """The frequency response of a discrete SISO loop on the grid of :func:`loop_margins`,
    computed once; :meth:`margins` judges ``scale * L`` for any ``scale`` from it.

    A VCM gain factor ``g`` multiplies the plant and so the loop (``L_g = g L``, the
    controller being fixed): the margins at every gain factor of a population come
    from one response (:mod:`vsme.design.verdict`).

    Parameters
    ----------
    L, dt, f_min, points, extra_hz, response
        As :func:`loop_margins`.
    """

    def __init__(self, L: Any, dt: float, *, f_min: float = 1.0, points: int = 4000, extra_hz: Any = None,
                 response: Any = None) -> None:
        self.A, self.B, self.C, self.D = (np.atleast_2d(np.asarray(a, dtype=float)) for a in L)
        self.dt = float(dt)
        self._resolvent = Resolvent(self.A, self.B, self.C, self.D)
        self._response = response
        fny = 0.5 / dt
        f = np.geomspace(f_min, fny * (1 - 1e-9), points)
        if extra_hz is not None:
            ex = np.asarray(extra_hz, dtype=float).ravel()
            ex = ex[np.isfinite(ex) & (ex > f_min) & (ex < fny * (1 - 1e-9))]
            f = np.unique(np.concatenate([f, ex]))
        self.f = f
        self.H = self.resp(f)

    def resp(self, f: Any) -> Any:
        """``L(e^{j 2 pi f dt})`` at the frequencies ``f`` (Hz), complex, the shape of ``f``."""
        if self._response is not None:
            return np.asarray(self._response(np.asarray(f, dtype=float)), dtype=complex)
        z = np.exp(2j * np.pi * np.asarray(f, dtype=float) * self.dt)
        return self._resolvent(z)[..., 0, 0]

    def critical_gains(self) -> list[float]:
        """The factors ``k > 0`` at which ``k L`` passes through ``-1``: ``-1 / L`` at every
        frequency where ``L`` is real and negative (the phase crossings, and the Nyquist
        frequency ``z = -1``). Closed-loop poles cross the unit circle only there, so
        stability is the same for every factor between two consecutive ones."""
        H, f = self.H, self.f
        out = []
        im = H.imag
        for i in np.nonzero((np.sign(im[:-1]) != np.sign(im[1:])) & (H.real[:-1] + H.real[1:] < 0))[0]:
            fp = brentq(lambda x: float(complex(self.resp(x)).imag), f[i], f[i + 1], xtol=1e-9 * f[i])
            Lp = complex(self.resp(fp))
            if Lp.real < 0:
                out.append(-1.0 / Lp.real)
        Lny = complex(self.resp(np.array([0.5 / self.dt]))[0])
        if Lny.real < 0 and abs(Lny.imag) <= 1e-9 * max(1.0, abs(Lny)):
            out.append(-1.0 / Lny.real)
        return sorted(out)

    def margins(self, closed_loop: Array, scale: float = 1.0, *, nyquist: bool = True) -> LoopMargins:
        """The verdict on ``scale * L`` with its closed-loop matrix (module docstring)."""
        g = float(scale)
        f = self.f
        H = g * self.H

        def resp(x: Any) -> Any:
            return g * self.resp(x)

        lm = np.log(np.abs(H))
        cross: list[float] = []
        down: list[bool] = []
        for i in np.nonzero(np.sign(lm[:-1]) != np.sign(lm[1:]))[0]:
            fc = brentq(lambda x: math.log(abs(complex(resp(x)))), f[i], f[i + 1], xtol=1e-9 * f[i])
            cross.append(float(fc))
            down.append(bool(lm[i] > lm[i + 1]))
        pms = [(crossing_phase_margin(complex(resp(fc))), fc) for fc in cross]
        first = next((i for i, d in enumerate(down) if d), None)
        im = H.imag
        pcs: list[tuple[float, float]] = []
        for i in np.nonzero((np.sign(im[:-1]) != np.sign(im[1:])) & (H.real[:-1] + H.real[1:] < 0))[0]:
            fp = brentq(lambda x: float(complex(resp(x)).imag), f[i], f[i + 1], xtol=1e-9 * f[i])
            Lp = complex(resp(fp))
            if Lp.real < 0:
                pcs.append((float(-20.0 * math.log10(abs(Lp.real))), float(fp)))
        gm = min(pcs, key=lambda t: abs(t[0])) if pcs else None
        d1 = np.abs(1.0 + H)
        j = int(np.argmin(d1))
        lo, hi = f[max(j - 1, 0)], f[min(j + 1, f.size - 1)]
        mm = float(d1[j])
        if hi > lo:
            r = minimize_scalar(lambda x: abs(1.0 + complex(resp(x))), bounds=(lo, hi), method="bounded",
                                options={"xatol": 1e-9 * lo})
            mm = min(mm, float(r.fun))
        eig = np.linalg.eigvals(closed_loop)
        rho = float(np.max(np.abs(eig)))
        stable = rho < 1.0
        return LoopMargins(
            stable=stable, max_pole_magnitude=rho,
            crossover_hz=None if first is None else cross[first],
            phase_margin_deg=None if first is None else pms[first][0],
            min_phase_margin_deg=min(p for p, _ in pms) if pms else None,
            gain_margin_db=None if gm is None else gm[0], phase_crossover_hz=None if gm is None else gm[1],
            modulus_margin=mm, crossings_hz=cross, phase_crossings_hz=[p for _, p in pcs],
            nyquist_agrees=_nyquist_count_agrees(self.A, self._resolvent, closed_loop, stable, g) if nyquist else True,
        )


def _nyquist_count_agrees(A: Array, resolvent: Resolvent, closed_loop: Array, stable: bool, scale: float = 1.0) -> bool:
    """Argument principle on ``|z| = rho`` (slightly above 1) for ``F = 1 + scale L``: the
    number of closed-loop poles inside is the winding number of ``F`` plus the open-loop
    poles inside; the loop is stable when that is every closed-loop pole."""
    rho = 1.0 + 1e-4
    ol = np.linalg.eigvals(A)
    near = np.abs(np.angle(ol[np.abs(np.abs(ol) - 1.0) < 1e-3])) if ol.size else np.zeros(0)
    # a coarse contour, dense near the angles of the open-loop poles close to the
    # circle (and 0, pi), refined where the phase of F moves by more than 0.5 rad
    # between neighbours, so that the unwrapping cannot skip a turn
    base = np.linspace(-np.pi, np.pi, 2001)
    extra = [a + s * np.geomspace(1e-7, 0.05, 60) for a in np.r_[0.0, near] for s in (-1.0, 1.0)]
    th = np.unique(np.concatenate([base] + extra))
    th = th[(th >= -np.pi) & (th <= np.pi)]

    def F(t: Array) -> CArray:
        return 1.0 + scale * resolvent(rho * np.exp(1j * t))[:, 0, 0]

    Fz = F(th)
    for _ in range(30):
        jump = np.abs(np.angle(Fz[1:] / Fz[:-1]))
        idx = np.nonzero(jump > 0.5)[0]
        if idx.size == 0:
            break
        mid = 0.5 * (th[idx] + th[idx + 1])
        th = np.insert(th, idx + 1, mid)
        Fz = np.insert(Fz, idx + 1, F(mid))
    ang = np.unwrap(np.angle(Fz))
    winding = int(round((ang[-1] - ang[0]) / (2 * np.pi)))
    p_in = int(np.sum(np.abs(ol) < rho))
    z_in = winding + p_in
    return bool((z_in == closed_loop.shape[0]) == stable)
