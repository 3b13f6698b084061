"""A modal table fitted to a measured frequency response (``vsme fit``).

The model is the modal form of :mod:`vsme.plant.modes` with the input delay,

.. math::

    P(s) = K_f e^{-s T_d} \\Big( \\frac{1}{s^2 + 2 \\zeta_s \\omega_s s + \\omega_s^2}
           + \\sum_i \\frac{k_i}{s^2 + 2 \\zeta_i \\omega_i s + \\omega_i^2} \\Big),

real residues ``k_i`` relative to the rigid body, the spring ``omega_s`` optional
(``K_f / s^2`` without it). The fit (:func:`fit_modal`), on the points of the band:

1. **Candidate resonances** from SciPy's AAA rational approximation of the
   rigid-body-normalised response ``s^2 H`` (:func:`~vsme.plant._fit_steps.aaa_candidates`):
   its lightly damped poles (``zeta < 0.5``) with natural frequency in the band,
   found in rounds with the poles found so far damped out.
2. **Delay**: the ``Td`` in ``[0, 1 ms]`` (and at most :data:`DELAY_MAX_CYCLES` periods
   of the band's highest frequency, so that the search resolves the phase) that minimises the least-squares residual of
   the modal gains on the candidates damped less than :data:`DELAY_ZETA` (broader
   poles could stand in for part of the delay), over the band's top decade (at least
   its upper half of the points), where the delay shows and the spring does not (a
   grid, then a 1-D search); then step 1 again on the response with that delay
   removed.
3. **Forward selection**: from the rigid body alone, each step adds the candidate
   resonance (or the spring: the candidates below the lowest resonance and a grid of
   spring frequencies and dampings) whose modal gains, by linear least squares on the
   relative complex error, lower the residual most, then refines every parameter
   with ``scipy.optimize.least_squares`` on the relative complex error ``(P - H) / H``
   (analytic Jacobian), the delay held; then searches the delay again near its value
   on the new poles. A step is kept when the refinement lowers the weighted residual
   sum of squares significantly (an F-test at level :data:`SIGNIFICANCE`; 3
   parameters per resonance, 2 for the spring) and leaves the new resonance off the
   bounds of the refinement (natural frequency in ``[f1 / 2, 2 f2]``, so that a mode
   just outside the band can shape it, damping below 0.5), the spring inside
   ``[f1 / 30, f2 / 4]`` with damping in ``(1e-4, 10)`` and below every resonance
   (``f1, f2``: the band); otherwise the next of the three best options is tried.
4. **How many resonances** (``n_modes=None``): the first model of the selection whose
   largest errors over the band, with the delay refined too, are within
   :data:`CRITERION_DB` and :data:`CRITERION_DEG` (the smallest number of
   resonances, in the order the selection adds them, that meets the criterion). If
   none does, the selection goes on while steps pass the F-test (at most
   :data:`MAX_AUTO_MODES` resonances) and the result says the criterion is not met.
   The model is then pruned: resonances on the same pole are merged, and while one
   can be dropped with the rest, refined, still meeting the criterion (or, when it
   is not met, without a significant rise of the residual by the F-test), it is
   dropped (a resonance placed early at a compromise between two true ones can leave
   a redundant pair behind). ``n_modes=N`` selects exactly N resonances (steps need
   only lower the residual), without pruning.
5. **The spring** is kept whenever a step with it passes the F-test; if the selection
   did not take it, it is tried once more on the final model. Last, every parameter
   is refined once more, the delay included, to a tighter tolerance.

The frequency grid must resolve the narrowest resonance: several points inside its
half-power bandwidth ``2 zeta f``.

Units: ``H`` in whatever unit is given (the CLI converts tracks to rad of pivot angle
first), ``K_f`` in that unit times rad^2/s^2 per A, so rad/(s^2 A) for a response in
rad/A, as :attr:`vsme.plant.drive.DriveModel.vcm_gain`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._errors import ConfigError, ParameterError
from .._paths import input_file, show_path
from .._validate import clip, shorten
from . import _fit_steps as st
from ._fit_select import (
    CRITERION_DB,
    CRITERION_DEG,
    DELAY_MAX_CYCLES,
    DELAY_MAX_S,
    DELAY_ZETA,
    MAX_AUTO_MODES,
    MAX_MODES,
    SIGNIFICANCE,
    Selection,
    delay_limit,
)
from .modes import MAX_MODE_HZ, Mode

__all__ = ["FitResult", "read_frf", "fit_modal", "fit_toml", "FRF_HEADER", "MIN_POINTS", "MAX_POINTS",
           "MAX_FRF_BYTES", "FIT_MIN_HZ", "FIT_MAX_HZ",
           "CRITERION_DB", "CRITERION_DEG", "SIGNIFICANCE", "MAX_AUTO_MODES", "MAX_MODES",
           "DELAY_MAX_S", "DELAY_MAX_CYCLES", "DELAY_ZETA"]

Array = NDArray[np.float64]
CArray = NDArray[np.complex128]

#: The header line of a frequency-response CSV file.
FRF_HEADER = ("frequency_hz", "real", "imag")
#: Fewest points of a fit (in the band).
MIN_POINTS = 20
#: Most data rows of a file.
MAX_POINTS = 100_000
#: Largest frequency-response file read (bytes).
MAX_FRF_BYTES = 16 * 2**20
#: Highest frequency of a fitted band (Hz): its resonances may lie up to twice as high (and 1 %),
#: and a drive's modes reach :data:`~vsme.plant.modes.MAX_MODE_HZ`.
FIT_MAX_HZ = MAX_MODE_HZ / (1.01 * st.MODE_REACH)
#: Lowest frequency of a fitted band (Hz): ``(2 pi f)^2`` and its products stay normal
#: floating-point numbers.
FIT_MIN_HZ = 1e-100
@dataclass(frozen=True)
class FitResult:
    """A modal table fitted to a frequency response, with its quality.

    Parameters
    ----------
    vcm_gain : float
        ``K_f`` (rad/(s^2 A) for a response in rad/A).
    modes : tuple of Mode
        Resonances, by frequency (``k`` relative to the rigid body).
    delay_s : float
        Input delay ``Td`` (s).
    spring_hz, spring_damping : float
        The rigid body's spring (Hz, -); ``0.0`` when no spring was fitted.
    max_mag_error_db, max_phase_error_deg : float
        Largest ``|20 log10 |P/H||`` (dB) and ``|arg(P/H)|`` (deg) over the band.
    rms_error : float
        RMS of the relative complex error ``|P/H - 1|`` over the band.
    band_hz : tuple of float
        ``(f1, f2)`` (Hz), the fitted frequencies being ``f1 <= f <= f2``.
    n_points : int
        Points in the band.
    meets_criterion : bool
        Both largest errors within :data:`CRITERION_DB` and :data:`CRITERION_DEG`.
    n_candidates : int
        Candidate resonances from AAA.
    noise_level : float
        Relative noise estimated from the data (RMS; clamped to ``[1e-4, 0.03]``; it sets
        the AAA tolerances only).
    vcm_gain_std, delay_std_s : float
        Standard errors of ``K_f`` and ``Td`` (``nan`` if not determined).
    spring_std : tuple of float
        Standard errors of ``(spring_hz, spring_damping)``; ``(0.0, 0.0)`` without a spring.
    mode_std : tuple of tuple of float
        Standard errors ``(frequency_hz, damping, gain)`` per resonance, as ``modes``.
    """

    vcm_gain: float
    modes: tuple[Mode, ...]
    delay_s: float
    spring_hz: float
    spring_damping: float
    max_mag_error_db: float
    max_phase_error_deg: float
    rms_error: float
    band_hz: tuple[float, float]
    n_points: int
    meets_criterion: bool
    n_candidates: int
    noise_level: float
    vcm_gain_std: float
    delay_std_s: float
    spring_std: tuple[float, float]
    mode_std: tuple[tuple[float, float, float], ...]

    @property
    def has_spring(self) -> bool:
        """True when a spring was fitted."""
        return self.spring_hz > 0.0

    def response(self, f_hz: Any) -> CArray:
        """The fitted response at ``f_hz`` (Hz, any shape), in the unit of the fitted data."""
        f = np.asarray(f_hz, dtype=float)
        p = st.ModalParams(self.vcm_gain, self.delay_s,
                           (2 * math.pi * self.spring_hz, self.spring_damping) if self.has_spring else None,
                           tuple((m.omega, m.damping) for m in self.modes), tuple(m.gain for m in self.modes))
        return st.response(2j * math.pi * f.ravel(), p).reshape(f.shape)


# ------------------------------------------------------------------ reading
def read_frf(path: str | Path) -> tuple[Array, CArray]:
    """Read a frequency-response CSV file: header ``frequency_hz,real,imag``, then one
    point a line.

    Parameters
    ----------
    path : str or Path
        UTF-8 text of at most :data:`MAX_FRF_BYTES`; blank lines are skipped.

    Returns
    -------
    f_hz : ndarray, shape (n,)
        Frequencies (Hz), > 0 and strictly increasing, ``MIN_POINTS <= n <= MAX_POINTS``.
    H : ndarray of complex, shape (n,)
        The response ``real + j imag`` (finite, nonzero), in the file's unit.

    Raises
    ------
    ConfigError
        Named ``FRF``, with the line at fault: missing or unreadable file, wrong
        header, a row without three numbers, a non-numeric or non-finite entry, a
        frequency <= 0 or not above the one before, a zero response, too few or too
        many rows.
    """
    raw = input_file(path, "FRF", MAX_FRF_BYTES)
    where = show_path(path)
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise ConfigError("FRF", f"{where} is not UTF-8 text") from None
    rows = [(i + 1, line) for i, line in enumerate(text.splitlines()) if line.strip()]
    if not rows:
        raise ConfigError("FRF", f"{where} is empty; expected the header {','.join(FRF_HEADER)} and data rows")
    head_no, head = rows[0]
    if tuple(c.strip() for c in head.split(",")) != FRF_HEADER:
        raise ConfigError("FRF", f"{where} line {head_no}: expected the header {','.join(FRF_HEADER)}, got "
                                 f"{shorten(head)}")
    data = rows[1:]
    if len(data) > MAX_POINTS:
        raise ConfigError("FRF", f"{where} has {len(data)} data rows; at most {MAX_POINTS} are read")
    if len(data) < MIN_POINTS:
        raise ConfigError("FRF", f"{where} has {len(data)} data rows; a fit needs at least {MIN_POINTS}")
    vals = np.empty((len(data), 3))
    for j, (no, line) in enumerate(data):
        cells = line.split(",")
        if len(cells) != 3:
            raise ConfigError("FRF", f"{where} line {no}: expected 3 comma-separated numbers, got {len(cells)} "
                                     f"fields: {shorten(line)}")
        for c, cell in enumerate(cells):
            try:
                v = float(cell)
            except ValueError:
                raise ConfigError("FRF", f"{where} line {no}: {FRF_HEADER[c]} {shorten(cell.strip())} is not a "
                                         "number") from None
            if not math.isfinite(v):
                raise ConfigError("FRF", f"{where} line {no}: {FRF_HEADER[c]} must be finite, got {cell.strip()}")
            vals[j, c] = v
    f, H = vals[:, 0], vals[:, 1] + 1j * vals[:, 2]
    try:
        _check_data(f, H)
    except ParameterError as exc:
        k = int(exc.name)
        raise ConfigError("FRF", f"{where} line {data[k][0]}: {exc.reason}") from None
    return f, H


def _check_data(f: Array, H: CArray) -> None:
    """Frequencies > 0 and increasing, response nonzero; ParameterError named by the row index."""
    bad = np.flatnonzero(f <= 0.0)
    if bad.size:
        raise ParameterError(str(bad[0]), f"frequency_hz must be > 0, got {f[bad[0]]:g}")
    bad = np.flatnonzero(np.diff(f) <= 0.0)
    if bad.size:
        i = int(bad[0]) + 1
        raise ParameterError(str(i), f"frequencies must increase, {f[i]:.10g} follows {f[i - 1]:.10g}")
    bad = np.flatnonzero(H == 0.0)
    if bad.size:
        raise ParameterError(str(bad[0]), "the response is 0 (each point is weighted by 1/|H|)")


# ------------------------------------------------------------------ fitting
def _as_data(f_hz: Any, H: Any) -> tuple[Array, CArray]:
    try:
        f = np.asarray(f_hz, dtype=float)
        h = np.asarray(H, dtype=complex)
    except (TypeError, ValueError):
        raise ParameterError("f_hz", "expected arrays of frequencies (Hz) and complex responses") from None
    if f.ndim != 1 or h.shape != f.shape:
        raise ParameterError("H", f"expected two 1-D arrays of the same length, got shapes {f.shape} and {h.shape}")
    if not (np.all(np.isfinite(f)) and np.all(np.isfinite(h))):
        raise ParameterError("H", "must contain only finite values")
    try:
        _check_data(f, h)
    except ParameterError as exc:
        raise ParameterError("f_hz" if "frequenc" in exc.reason else "H", f"entry {exc.name}: {exc.reason}") from None
    return f, h


def fit_modal(f_hz: Any, H: Any, *, n_modes: int | None = None,
              band_hz: tuple[float, float] | None = None) -> FitResult:
    """Fit the modal form with delay to a frequency response (module docstring).

    Parameters
    ----------
    f_hz : array_like, shape (n,)
        Frequencies (Hz), > 0, strictly increasing.
    H : array_like of complex, shape (n,)
        The response at ``f_hz``, finite and nonzero, e.g. rad/A (head position as
        pivot angle per A of VCM current).
    n_modes : int or None
        Resonances to keep, ``0 <= n_modes <= MAX_MODES``; None: the smallest number
        meeting the 1 dB / 5 deg criterion (module docstring, step 4).
    band_hz : (float, float) or None
        Fit only ``f1 <= f <= f2`` (Hz), inside the data's range, ``f1 < f2``, with at
        least :data:`MIN_POINTS` points; None: every point.

    Returns
    -------
    FitResult

    Raises
    ------
    ParameterError
        Named ``f_hz``, ``H``, ``n_modes`` (negative, too many, or more than the
        data can give) or ``band_hz``.
    """
    f, h = _as_data(f_hz, H)
    if band_hz is None:
        lo, hi = float(f[0]), float(f[-1])
    else:
        try:
            lo, hi = (float(x) for x in band_hz)
        except (TypeError, ValueError):
            raise ParameterError("band_hz", f"expected two frequencies (Hz), got {shorten(band_hz)}") from None
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise ParameterError("band_hz", f"must be two finite frequencies F1 < F2 (Hz), got {lo:g} {hi:g}")
        if lo < f[0] or hi > f[-1]:
            raise ParameterError("band_hz", f"{lo:g}-{hi:g} Hz is outside the data ({f[0]:g}-{f[-1]:g} Hz)")
    if lo < FIT_MIN_HZ or hi > FIT_MAX_HZ:
        name = "band_hz" if band_hz is not None else "f_hz"
        raise ParameterError(name, f"the band {lo:g}-{hi:g} Hz reaches beyond {FIT_MIN_HZ:g}-{FIT_MAX_HZ:g} Hz: the "
                                   f"fit's resonances may lie up to {st.MODE_REACH:g} times its top and a drive's "
                                   f"modes up to {MAX_MODE_HZ:g} Hz, and below {FIT_MIN_HZ:g} Hz (2 pi f)^2 leaves the "
                                   "floating-point range; fit a band inside")
    inband = (f >= lo) & (f <= hi)
    n = int(inband.sum())
    if n < MIN_POINTS:
        raise ParameterError("band_hz", f"holds {n} points of the data; a fit needs at least {MIN_POINTS}")
    f, h = f[inband], h[inband]
    if n_modes is not None:
        if isinstance(n_modes, bool) or not isinstance(n_modes, (int, np.integer)) or not 0 <= n_modes <= MAX_MODES:
            raise ParameterError("n_modes", f"must be an integer 0..{MAX_MODES}, got {shorten(n_modes)}")
        if 3 * int(n_modes) + 4 > n:
            raise ParameterError("n_modes", f"{n_modes} resonances need at least {3 * int(n_modes) + 4} points; the "
                                            f"band holds {n}")

    # the response's scale, a power of two (exact): the fit sees K_f near 1 in any unit
    scale = _scale_exponent(f, h)
    h = np.ldexp(h.real, -scale) + 1j * np.ldexp(h.imag, -scale)
    with np.errstate(over="raise", divide="raise", invalid="raise", under="ignore"):
        try:
            res = _fit(f, h, n_modes, lo, hi, n)
        except ParameterError:
            raise
        except (np.linalg.LinAlgError, FloatingPointError, ZeroDivisionError, OverflowError, ValueError) as exc:
            why = f"{type(exc).__name__}: {clip(str(exc), 60)}"
            raise ParameterError("H", f"the fit failed numerically ({why}) on {f[0]:g}-{f[-1]:g} Hz; the data are "
                                      "outside the range the fit handles") from None
    kf, kf_sd = float(np.ldexp(res.vcm_gain, scale)), float(np.ldexp(res.vcm_gain_std, scale))
    if not math.isfinite(kf) or kf == 0.0:
        raise ParameterError("H", f"the response's magnitude ({np.abs(h[0]) * 2.0**scale:.3g} at {f[0]:g} Hz) gives a "
                                  "K_f beyond the floating-point range")
    return dataclasses.replace(res, vcm_gain=kf, vcm_gain_std=kf_sd)


def _scale_exponent(f: Array, h: CArray) -> int:
    """``k`` with ``2**k`` the median of ``|(2 pi f)^2 H|`` to the nearest power of two,
    from logarithms (no product over- or underflows)."""
    lg = 2.0 * np.log2(2 * math.pi * f) + np.log2(np.abs(h))
    return int(np.round(np.median(lg)))


def _fit(f: Array, h: CArray, n_modes: int | None, lo: float, hi: float, n: int) -> FitResult:
    """:func:`fit_modal` on data of unit scale (the steps of the module docstring)."""
    s: CArray = (2j * math.pi * f).astype(np.complex128)
    G = s * s * h
    w_lo, w_hi = 2 * math.pi * float(f[0]), 2 * math.pi * float(f[-1])
    sigma = min(max(st.noise_level(G), 1e-4), 0.03)
    b = max(1, n // 500)
    first = st.aaa_candidates(st.block_mean(s, b), st.block_mean(G, b), w_lo, w_hi, sigma / math.sqrt(b))
    wt = 1.0 / np.abs(h)
    light = [c for c in first if c[1] < DELAY_ZETA]  # broad poles could stand in for a delay
    top = f >= min(f[-1] / 10.0, f[n // 2])  # where the delay shows, above the spring's reach
    delay = st.delay_search(s[top], h[top], wt[top], st.basis(s[top], light, None), delay_limit(float(f[-1])))
    cands = st.aaa_candidates(s, G * np.exp(s * delay), w_lo, w_hi, sigma)

    sel = Selection(s, h, cands, delay)
    if sel.rigid_gain <= 0.0:
        raise ParameterError("H", "the rigid body's gain comes out negative: the response has the sign of "
                                  "-K_f/s^2 (position against current); give it with the opposite sign")
    if n_modes is None:
        while not sel.meets() and len(sel.state.p.modes) < MAX_AUTO_MODES:
            if not sel.step(modes=True, spring=True, test_modes=True):
                break
        sel.prune(criterion=sel.meets())
    else:
        while len(sel.state.p.modes) < n_modes:
            if not sel.step(modes=True, spring=True, test_modes=False):
                raise ParameterError("n_modes", f"only {len(sel.state.p.modes)} resonances could be fitted in the "
                                                f"band ({len(cands)} candidates from AAA); ask for at most "
                                                f"{len(sel.state.p.modes)}")
    sel.polish()
    if sel.state.p.spring is None and sel.step(modes=False, spring=True, test_modes=True, free_delay=True):
        sel.polish()
    return _result(sel, (lo, hi), len(cands), sigma)


def _result(sel: Selection, band: tuple[float, float], n_cands: int, sigma: float) -> FitResult:
    p = sel.state.p
    db, deg, rms = sel.quality()
    kf_sd, td_sd, sp_sd, md_sd = st.std_errors(sel.s, sel.H, sel.wt, p)
    two_pi = 2 * math.pi
    order = sorted(range(len(p.modes)), key=lambda i: p.modes[i][0])
    modes = tuple(Mode(p.modes[i][0] / two_pi, p.modes[i][1], p.gains[i]) for i in order)
    mode_std = tuple((md_sd[i][0] / two_pi, md_sd[i][1], md_sd[i][2]) for i in order)
    spring_hz, spring_z = (p.spring[0] / two_pi, p.spring[1]) if p.spring is not None else (0.0, 0.0)
    spring_std = (sp_sd[0] / two_pi, sp_sd[1]) if sp_sd is not None else (0.0, 0.0)
    return FitResult(vcm_gain=p.kf, modes=modes, delay_s=p.delay, spring_hz=spring_hz, spring_damping=spring_z,
                     max_mag_error_db=db, max_phase_error_deg=deg, rms_error=rms, band_hz=band,
                     n_points=len(sel.s), meets_criterion=db <= CRITERION_DB and deg <= CRITERION_DEG,
                     n_candidates=n_cands, noise_level=sigma, vcm_gain_std=kf_sd, delay_std_s=td_sd,
                     spring_std=spring_std, mode_std=mode_std)


# ------------------------------------------------------------------ printing
def _num(x: float) -> str:
    """A float with 10 significant digits as TOML (always with a point or an exponent):
    enough that a resonance of damping 1e-3 printed gives back its response to 1e-6."""
    return repr(float(f"{x:.10g}"))


def fit_toml(result: FitResult, *, tpi: float | None = None, arm_length_m: float | None = None) -> str:
    """The fitted ``[drive]`` keys as TOML, with the fit summarised in comments.

    ``vcm_gain``, ``delay_s``, ``modes`` (``[]`` when no resonance was fitted, so that
    the preset's table is not used) and, when fitted, ``spring_hz`` and
    ``spring_damping``. ``tpi`` and ``arm_length_m``, when given (the response was
    converted from tracks with them), are keys too: the track pitch they make is part
    of the fitted drive, so the output loaded alone is that drive (pasted into a
    configuration that sets them as well, TOML refuses the repeated key, loudly).

    Examples
    --------
    >>> r = FitResult(1e4, (Mode(4100.0, 0.02, -0.1),), 2e-5, 0.0, 0.0, 0.1, 1.0, 0.01, (10.0, 2e4), 100,
    ...               True, 3, 0.01, 1.0, 1e-8, (0.0, 0.0), ((1.0, 1e-4, 1e-3),))
    >>> print(fit_toml(r).split("[drive]")[1])
    <BLANKLINE>
    vcm_gain = 10000.0
    delay_s = 2e-05
    modes = [
        [4100.0, 0.02, -0.1],
    ]
    <BLANKLINE>
    """
    r = result
    verdict = "met" if r.meets_criterion else "NOT met"
    parts = [f"{len(r.modes)} resonance{'s' if len(r.modes) != 1 else ''}"] + (["the spring"] if r.has_spring else [])
    lines = [f"# vsme fit: K_f, {', '.join(parts)} and the delay fitted to {r.n_points} points, "
             f"{r.band_hz[0]:g}-{r.band_hz[1]:g} Hz",
             f"# largest error {r.max_mag_error_db:.3g} dB / {r.max_phase_error_deg:.3g} deg (criterion "
             f"{CRITERION_DB:g} dB / {CRITERION_DEG:g} deg: {verdict}); RMS relative error {100 * r.rms_error:.3g} %"]
    lines.append("[drive]")
    if tpi is not None and arm_length_m is not None:
        lines += ["# units: rad of pivot angle, tracks converted with this track pitch",
                  f"tpi = {float(tpi)!r}", f"arm_length_m = {float(arm_length_m)!r}"]  # exact
    lines += [f"vcm_gain = {_num(r.vcm_gain)}", f"delay_s = {_num(r.delay_s)}"]
    if r.has_spring:
        lines += [f"spring_hz = {_num(r.spring_hz)}", f"spring_damping = {_num(r.spring_damping)}"]
    if r.modes:
        lines.append("modes = [")
        lines += [f"    [{_num(m.frequency_hz)}, {_num(m.damping)}, {_num(m.gain)}]," for m in r.modes]
        lines.append("]")
    else:
        lines.append("modes = []")
    return "\n".join(lines) + "\n"
