"""Open-loop frequency response by Welch's method, paper Sec. 3.1, Fig. 4.

The paper estimated the loop of the (nonlinear) VSME from simulated data with
Welch's averaged periodograms (Welch 1967 [1]_) because a variable-structure loop has no
linearised model. Here the loop is broken at the measurement: a white excitation
``d(k)`` (rad, one value per frame) is added to the measured position, so the
controller sees ``e(k) = y(k) + n(k) + d(k)`` (``n``: PES noise and quantisation)
and drives the head to ``y``. With the loop transfer in the negative-feedback
convention of :func:`vsme.design.analysis.to_statespace` (``L = -P K``),

``L(f) = -S_ey(f) / S_ee(f)``,

the H1 estimate from ``e`` to ``y`` (``scipy.signal.csd`` / ``welch``), with the
magnitude-squared coherence ``|S_ey|^2 / (S_ee S_yy)`` (``scipy.signal.coherence``)
telling where it holds.

Two analytic references, both frame-rate (``Ts``) python-control systems:

* the design loop, ``to_statespace(design, "loop")``: the lifted design model
  (rigid body ``K_f/s^2``, no delay) with the lifted linear controller (``v = 0``);
* the drive loop, :func:`drive_loop`: the simulated drive's own linear model
  (rigid body, spring, resonances) lifted at the frame rate with its input delay
  (fractional-delay ZOH), closed by the same lifted controller. For a drive without
  modes, delay and friction the two coincide.

References
----------
.. [1] P. D. Welch, "The use of fast Fourier transform for the estimation of power
   spectra", IEEE Trans. Audio Electroacoust. AU-15:70-73, 1967.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from .._errors import ConfigError, ParameterError
from ..design.analysis import lifted_controller, lifted_plant, to_statespace
from ..design.core import Design
from ..design.margins import crossing_phase_margin
from ..discretise.multirate import multirate_model
from ..plant.drive import DriveModel
from ..simulate.seeks import SeekSpec, simulate_seeks
from ..simulate.system import SeekSystem
from .context import ID_OPENLOOP, Context

if TYPE_CHECKING:
    import control

__all__ = ["LoopEstimate", "welch_loop", "identify_loop", "drive_loop", "response", "margins_from_response",
           "analytic_margins", "compare", "run_openloop"]

Array = NDArray[np.float64]
CArray = NDArray[np.complex128]


@dataclass(frozen=True, eq=False)
class LoopEstimate:
    """A Welch estimate of the frame-rate loop transfer.

    Attributes
    ----------
    f_hz : ndarray, shape (F,)
        Frequencies (Hz), 0 to the frame Nyquist frequency.
    L : ndarray, complex, shape (F,)
        ``-S_ey / S_ee`` (dimensionless: rad per rad).
    coherence : ndarray, shape (F,)
        Magnitude-squared coherence of ``e`` and ``y``.
    n_averages : int
        Welch segments averaged (50 % overlap).
    """

    f_hz: Array
    L: CArray
    coherence: Array
    n_averages: int


def welch_loop(e: Array, y: Array, fs: float, nperseg: int) -> LoopEstimate:
    """``L = -S_ey / S_ee`` and the coherence, Hann windows of ``nperseg`` with 50 % overlap.

    Parameters
    ----------
    e : ndarray, shape (N,)
        What the controller sees, per frame (any length unit, same as ``y``).
    y : ndarray, shape (N,)
        Head position at the frame instants.
    fs : float
        Frame rate (Hz).
    nperseg : int
        Segment length (frames).
    """
    import scipy.signal as ss

    e = np.asarray(e, dtype=float)
    y = np.asarray(y, dtype=float)
    if e.shape != y.shape or e.ndim != 1:
        raise ParameterError("e", f"e and y must be 1-D of equal length, got {e.shape} and {y.shape}")
    if nperseg > e.size:
        raise ParameterError("nperseg", f"must be <= the record length ({e.size} frames), got {nperseg}")
    f, See = ss.welch(e, fs=fs, nperseg=nperseg)
    _, Sey = ss.csd(e, y, fs=fs, nperseg=nperseg)
    _, coh = ss.coherence(e, y, fs=fs, nperseg=nperseg)
    with np.errstate(divide="ignore", invalid="ignore"):
        L = -Sey / See
    n_avg = 1 + (e.size - nperseg) // (nperseg // 2)
    return LoopEstimate(f_hz=f, L=L, coherence=coh, n_averages=int(n_avg))


def identify_loop(system: SeekSystem, *, record_s: float, excitation_tracks: float, nperseg: int, seed: int = 0,
                  seek_id: int = ID_OPENLOOP) -> tuple[LoopEstimate, dict[str, Array]]:
    """Simulate track following with a white excitation at the measurement and estimate the loop.

    Parameters
    ----------
    system : SeekSystem
        The controller and drive (as for :func:`vsme.simulate.seeks.simulate_seeks`).
    record_s : float
        Record length (s).
    excitation_tracks : float
        RMS of the excitation per frame (tracks); Gaussian, seeded by ``seed``.
    nperseg : int
        Welch segment (frames).
    seed, seek_id : int
        Noise seed of the engine; ``seed`` and ``seek_id`` also seed the excitation.

    Returns
    -------
    estimate : LoopEstimate
    signals : dict
        ``e_tracks``, ``y_tracks`` per frame and ``excitation_tracks``.
    """
    mdl = system.design.model
    n_frames = int(np.ceil(record_s / mdl.Ts - 1e-9))
    rng = np.random.default_rng([seed, seek_id])
    d = rng.standard_normal(n_frames) * excitation_tracks
    spec = SeekSpec.uniform(0.0, n=1, first_id=seek_id, duration_s=n_frames * mdl.Ts)
    out = simulate_seeks(spec, system, seed=seed, record=[0], excitation_y=d * system.track_rad)
    tr = out.trajectories[0]
    e = tr["pes_tracks"][:: mdl.r][:n_frames]
    y = tr["position_tracks"][:: mdl.r][:n_frames]
    return welch_loop(e, y, 1.0 / mdl.Ts, nperseg), {"e_tracks": e, "y_tracks": y, "excitation_tracks": d}


def drive_loop(
    design: Design, drive: DriveModel, estimator: str = "vsme", gain_factor: float = 1.0
) -> control.StateSpace:
    """Analytic frame-rate loop of the simulated drive's linear model and the linear controller.

    The drive's continuous plant (:meth:`DriveModel.linear_model`, times ``gain_factor``)
    is discretised at the update period with its input delay (fractional-delay ZOH,
    :func:`vsme.discretise.zoh.zoh_delayed`), lifted to the frame rate
    (:func:`vsme.design.analysis.lifted_plant`) and closed by
    :func:`vsme.design.analysis.lifted_controller` (``v = 0``, no DAC/ADC, no friction).

    Returns
    -------
    control.StateSpace
        ``L = -P K`` at ``dt = Ts``.
    """
    import control

    mdl = design.model
    A, B, C = drive.linear_model()
    pm = multirate_model((A, B * gain_factor, C), 1.0 / mdl.Ts, mdl.r, delay_s=drive.delay_s, model_delay=True)
    est = design.estimator if estimator == "vsme" else design.conventional
    P = control.ss(*lifted_plant(pm), dt=mdl.Ts)
    K = control.ss(*lifted_controller(mdl, est, design.regulator, design.notches), dt=mdl.Ts)
    return -(P * K)


def response(sys: control.StateSpace, f_hz: Array) -> CArray:
    """Frequency response of a discrete SISO system at ``f_hz`` (Hz)."""
    f = np.asarray(f_hz, dtype=float)
    z = np.exp(2j * np.pi * f * sys.dt)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return np.array([complex(np.squeeze(sys(zi))) for zi in z])


def margins_from_response(f_hz: Array, L: CArray, mask: Array | None = None) -> dict[str, float | None]:
    """Crossover, phase margin and gain margin of a sampled loop response.

    Rules (the same for estimated and analytic responses):

    * crossover: the first frequency, ascending over the bins in ``mask``, where ``|L|``
      falls through 1, interpolated linearly in ``log f`` against ``log |L|``;
    * phase margin: ``180 - |angle(L)|`` (angle in ``(-180, 180]`` degrees: the angle
      of ``L`` from ``-1`` on the unit circle, the verdict's rule,
      :func:`vsme.design.margins.loop_margins`) at every crossing of ``|L| = 1`` from
      the crossover up (a resonance may touch 1 again); the smallest. (A crossing
      whose phase has wound past a full turn, ``L`` near ``+1``, is far from ``-1``:
      no longer a margin near -180 degrees, as ``180 + angle`` unwrapped would say.)
    * gain margin: ``-20 log10 |L|`` at the negative-real-axis crossings of ``L``
      above the crossover (``Im L`` changes sign with ``Re L < 0``, interpolated); the
      smallest.

    Only neighbouring bins that are both in ``mask`` are interpolated between.

    Returns
    -------
    dict
        ``crossover_hz``, ``phase_margin_deg``, ``gain_margin_db``,
        ``phase_crossover_hz`` (frequency of that gain margin); None where not found.
    """
    f = np.asarray(f_hz, dtype=float)
    L = np.asarray(L, dtype=complex)
    keep = np.isfinite(L) & (f > 0)
    if mask is not None:
        keep &= np.asarray(mask, dtype=bool)
    pair = keep[:-1] & keep[1:]
    out: dict[str, float | None] = {"crossover_hz": None, "phase_margin_deg": None, "gain_margin_db": None,
                                    "phase_crossover_hz": None}
    with np.errstate(divide="ignore"):
        lm = np.log(np.abs(L))
    cross = np.nonzero(pair & (np.sign(lm[:-1]) != np.sign(lm[1:])))[0]
    down = [i for i in cross if lm[i] >= 0 > lm[i + 1]]
    if not down:
        return out
    i0 = int(down[0])
    pms = []
    for i in cross[cross >= i0]:
        s = lm[i] / (lm[i] - lm[i + 1])
        fc = float(np.exp(np.log(f[i]) + s * (np.log(f[i + 1]) - np.log(f[i]))))
        Lc = L[i] + s * (L[i + 1] - L[i])
        pms.append((crossing_phase_margin(complex(Lc)), fc))
        if i == i0:
            out["crossover_hz"] = fc
    out["phase_margin_deg"] = min(pms)[0]
    gms = []
    for j in np.nonzero(pair)[0]:
        if j < i0:
            continue
        a, b = L[j], L[j + 1]
        if not (a.imag * b.imag < 0):
            continue
        t = a.imag / (a.imag - b.imag)
        Lx = a + t * (b - a)
        if Lx.real < 0:
            gms.append((float(-20.0 * np.log10(abs(Lx.real))), float(f[j] + t * (f[j + 1] - f[j]))))
    if gms:
        out["gain_margin_db"], out["phase_crossover_hz"] = min(gms)
    return out


def analytic_margins(sys: control.StateSpace) -> dict[str, float | None]:
    """python-control ``stability_margins`` of a frame-rate loop, in Hz and dB."""
    import control

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        gm, pm, _sm, wpc, wgc, _wms = control.stability_margins(sys)

    def fin(x: float) -> bool:
        return x is not None and np.isfinite(x)

    return {"crossover_hz": float(wgc / (2 * np.pi)) if fin(wgc) else None,
            "phase_margin_deg": float(pm) if fin(pm) else None,
            "gain_margin_db": float(20 * np.log10(gm)) if fin(gm) and gm > 0 else None,
            "phase_crossover_hz": float(wpc / (2 * np.pi)) if fin(wpc) else None}


def compare(est: LoopEstimate, ref: CArray, coh_min: float, band: tuple[float, float] | None = None) -> dict[str, Any]:
    """Magnitude (dB) and phase (deg) differences of an estimate from a reference.

    Over bins with coherence > ``coh_min`` (and inside ``band`` Hz if given): the
    largest, RMS and mean differences (``20 log10 |L_est / L_ref|``, ``angle(L_est / L_ref)``).
    """
    m = (est.coherence > coh_min) & (est.f_hz > 0) & np.isfinite(est.L)
    if band is not None:
        m &= (est.f_hz >= band[0]) & (est.f_hz <= band[1])
    if not np.any(m):
        return {"bins": 0, "band_hz": None, "max_mag_db": None, "max_phase_deg": None,
                "rms_mag_db": None, "rms_phase_deg": None, "mean_mag_db": None, "mean_phase_deg": None}
    ratio = est.L[m] / ref[m]
    dph = np.degrees(np.angle(ratio))
    ddb = 20 * np.log10(np.abs(ratio))
    return {"bins": int(m.sum()), "band_hz": [float(est.f_hz[m].min()), float(est.f_hz[m].max())],
            "max_mag_db": float(np.max(np.abs(ddb))), "max_phase_deg": float(np.max(np.abs(dph))),
            "rms_mag_db": float(np.sqrt(np.mean(ddb**2))), "rms_phase_deg": float(np.sqrt(np.mean(dph**2))),
            "mean_mag_db": float(np.mean(ddb)), "mean_phase_deg": float(np.mean(dph))}


def _dense(sys: control.StateSpace, fmax: float) -> dict[str, float | None]:
    """:func:`margins_from_response` of an analytic loop on a dense log grid up to ``fmax``."""
    f = np.geomspace(1.0, fmax, 6000)
    return margins_from_response(f, response(sys, f))


def run_openloop(ctx: Context) -> tuple[dict[str, Any], dict[str, Any]]:
    """Fig. 4: the loop with the VSME (Eq. 41 law) on the drive at normal temperature.

    Two simulated identifications with the same excitation and noise: the VSME with
    its discontinuous term (Eq. 41), and its linear part alone (``v = 0``), so that the
    effect of the nonlinear term on the estimate can be seen.

    Returns
    -------
    results : dict
        ``crossover_hz``, ``phase_margin_deg``, ``gain_margin_db`` of the Welch estimate
        (coherent bins only); ``analytic_drive_loop`` and ``analytic_design_loop``
        with the same rules on a dense grid, ``stability_margins`` from python-control;
        the comparison with the drive loop; the settings.
    traces : dict
        Frequencies, responses and coherences, for the figure.
    """
    rp = ctx.cfg.reproduce
    n_frames = int(np.ceil(ctx.sizes.ol_record_s / ctx.design.model.Ts - 1e-9))
    if rp.ol_nperseg > n_frames // 2:
        raise ConfigError(
            "reproduce.ol_nperseg",
            f"must be at most half the record ({n_frames} frames of "
            f"{ctx.sizes.ol_record_s:g} s), got {rp.ol_nperseg}; lengthen the record or shorten the segment",
        )
    kw: dict[str, Any] = dict(record_s=ctx.sizes.ol_record_s, excitation_tracks=rp.ol_excitation_tracks,
                              nperseg=rp.ol_nperseg, seed=ctx.seed)
    ctx.progress.stage("open loop (Welch)")
    est, _ = identify_loop(ctx.controller("vsme", "eq41"), **kw)
    ctx.progress.step()
    lin, _ = identify_loop(ctx.controller("vsme", "none"), **kw)
    ctx.progress.step()
    L_drive = drive_loop(ctx.design, ctx.drive)
    L_design = to_statespace(ctx.design, "loop")
    Hd = response(L_drive, est.f_hz)
    Hn = response(L_design, est.f_hz)
    cmin = rp.ol_coherence_min
    coh_ok = est.coherence > cmin
    fny = 0.5 / ctx.design.model.Ts
    res: dict[str, Any] = dict(margins_from_response(est.f_hz, est.L, coh_ok))
    res["source"] = "Welch estimate of the simulated loop, VSME with the Eq. 41 term, bins with coherence > %.2f" % cmin
    res["linear_part_estimate"] = margins_from_response(lin.f_hz, lin.L, lin.coherence > cmin)
    res["analytic_drive_loop"] = _dense(L_drive, fny)
    res["analytic_design_loop"] = _dense(L_design, fny)
    res["stability_margins_drive_loop"] = analytic_margins(L_drive)
    res["stability_margins_design_loop"] = analytic_margins(L_design)
    res["vs_drive_loop"] = compare(est, Hd, cmin)
    res["vs_drive_loop_crossover_band"] = compare(est, Hd, cmin, (500.0, 2000.0))
    res["linear_part_vs_drive_loop"] = compare(lin, Hd, cmin)
    fc = res["crossover_hz"]
    res["coherence_at_crossover"] = float(np.interp(fc, est.f_hz, est.coherence)) if fc else None
    res["settings"] = {"record_s": ctx.sizes.ol_record_s, "excitation_rms_tracks": rp.ol_excitation_tracks,
                       "nperseg": rp.ol_nperseg, "n_averages": est.n_averages, "coherence_min": cmin,
                       "frame_rate_hz": 1.0 / ctx.design.model.Ts, "resolution_hz": float(est.f_hz[1])}
    traces = {"f_hz": est.f_hz, "L_est": est.L, "coherence": est.coherence, "L_lin": lin.L,
              "coherence_lin": lin.coherence, "L_drive": Hd, "L_design": Hn, "coherence_min": cmin,
              "crossover_hz": fc}
    return res, traces
