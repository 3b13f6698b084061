"""Track-following records on the seek engine: the drive as it is simulated, not linearised.

:func:`engine_record` runs one record of a single-stage drive under vsme's own design
on the scalar seek engine (:func:`vsme.simulate.seeks.simulate_seeks`), the very loop
every seek runs: the estimator recursion with its discontinuous term (Eqs. 6-7, 41,
42; the law of ``[vsm] law``), the regulator in following mode (the reference is the
track: a tabulated zero), the DAC and PES quantisers, the DAC's saturation, the
Maxwell-slip pivot friction with its sliding (not only its pre-sliding spring) and the
input delay. It returns what :func:`vsme.simulate.follow_run.run_record` returns for the
linear loop, from the same disturbance sequences, so that the two can be set side by
side record by record.

How the sequences of :func:`vsme.simulate.disturbance_gen.generate` enter the engine:

* **torque** (per plant step, A): its mean over each control update, divided by the
  drive's gain factor (the engine multiplies its input by it; a torque disturbance
  does not scale with the VCM's gain), added to the input ``d`` updates early (``d``
  the whole updates of the drive's delay) so that it reaches the plant when the
  linear loop applies it; the fractional part of the delay shifts it by less than one
  update, which leaves the statistics of stationary sources unchanged;
* **position** (per plant step, rad): added to the head's position for the error at
  every control update, and to the measurement at every PES frame;
* **pes** (per frame, rad): added to the measurement.

The measurement's disturbance is added after the PES quantiser (the engine's
measurement excitation), which then quantises the head's position; with the
disturbances spanning many quantiser steps the quantisation error is the same
uniform noise either way. The engine's own PES and torque noise are off: the drive's
white noise is a source of ``[disturbance]`` (``pes_noise``, ``torque_noise``), drawn by
the same generator as for the linear loop.

The continuous error is sampled at the control updates (``r`` per frame), the linear
loop's at the plant steps (``r x substeps`` per frame). A record is ``saturated`` when
the DAC saturated in the kept part or not (the engine clips, the linear loop cannot)
and ``diverged`` when the error passes ``[follow] diverge_tracks`` or the seek engine's
own divergence test stopped the record.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from .._errors import ConfigError
from ..config.follow import FOLLOW_ENGINES
from .disturbance_gen import FollowInputs, RecordWindow
from .follow_run import RecordStats
from .follow_system import FollowSystem, engine_reason
from .follow_system import resolve_engine as resolve_engine
from .status import STATUS_DIVERGED, STATUS_SATURATED

if TYPE_CHECKING:
    from ..plant.secondary import Case
    from .system import SeekSystem

# engine_reason and resolve_engine are defined in .follow_system (FollowSystem.engine needs
# them, and this module needs FollowSystem) and importable from here as before
__all__ = ["engine_record", "case_seek_system", "ENGINES", "EXACT_BITS", "MAX_ENGINE_UPDATES"]

Array = NDArray[np.float64]

#: ``[follow] engine``: ``seek`` (this module), ``linear`` (the exact lifted linear loop),
#: ``auto`` (the seek engine wherever it can run the loop).
ENGINES = FOLLOW_ENGINES


#: Most control updates of one record on the seek engine (its trajectory, ten channels
#: of float64, is 84 MB at this length: 23 s of the preset).
MAX_ENGINE_UPDATES = 1 << 20

#: Converter resolution of a run "with exact converters" (the schema's finest: a DAC
#: step of 2 full scale / 2**32, far below every disturbance).
EXACT_BITS = 32


def case_seek_system(fs: FollowSystem, case: Case, *, exact_converters: bool = False) -> SeekSystem:
    """vsme's design (fixed, on the nominal drive) in the loop with the drive of ``case``
    (its DAC and ADC at :data:`EXACT_BITS` with ``exact_converters``)."""
    if fs.seek is None:
        raise ConfigError("follow.engine", engine_reason(fs))
    drive = fs.case_drive(case)
    if exact_converters:
        drive = drive.replace(dac_bits=EXACT_BITS, adc_bits=EXACT_BITS)
    return fs.seek.replace(drive=drive)


def engine_record(system: SeekSystem, fi: FollowInputs, window: RecordWindow, *, substeps: int, record: int,
                  diverge_tracks: float) -> RecordStats:
    """One record of ``system`` driven by the sequences ``fi`` (module docstring).

    Parameters
    ----------
    system : SeekSystem
        vsme's design and the case's drive (:func:`case_seek_system`).
    fi : FollowInputs
        The record's sequences at the plant step (``r x substeps`` per frame).
    window : RecordWindow
        Whole frames (vsme's generator).
    substeps : int
        Plant steps of ``fi`` per control update.
    record : int
        The record's number (the seek id of the engine's run).
    diverge_tracks : float
        ``[follow] diverge_tracks``.
    """
    from .seeks import SeekSpec, simulate_seeks

    mdl = system.design.model
    r, S = int(mdl.r), int(substeps)
    F = r * S
    n_frames = window.n_frames
    n_upd = n_frames * r
    if window.n_fine != n_frames * F:
        raise ConfigError("follow.engine", "the seek engine runs whole PES frames")
    tr = system.track_rad
    gain = float(system.drive.gain_factor)
    d = int(system.plan.d)
    tau = np.asarray(fi.torque, dtype=float).reshape(n_upd, S).mean(axis=1) / gain
    exc_u = np.zeros(n_upd)
    exc_u[:max(n_upd - d, 0)] = tau[d:]
    pos_upd = np.asarray(fi.position, dtype=float)[::S][:n_upd]
    exc_y = np.asarray(fi.position, dtype=float)[::F][:n_frames] + np.asarray(fi.pes, dtype=float)[:n_frames]
    spec = SeekSpec(0.0, 1.0, 1.0, 0.0, record, duration_s=n_frames * mdl.Ts)
    res = simulate_seeks(spec, system, seed=0, record=[0], reference=np.zeros((n_upd + 1, 2)), excitation_u=exc_u,
                         excitation_y=exc_y, controller="python", engine="scalar")
    trj = res.trajectories[0]
    n = len(trj["t_s"])
    engine_status = int(res.metrics["status"][0])
    first_upd = -(-window.first // S)
    first_frame = -(-window.first // F)
    if n < n_upd or engine_status == STATUS_DIVERGED:
        nan = math.nan
        return RecordStats("diverged", nan, nan, math.inf, np.array([math.inf]), np.array([nan]), 0.0, np.zeros(0))
    err = trj["position_tracks"] * tr + pos_upd
    pes = trj["pes_tracks"][::r] * tr
    u = trj["current_a"]
    kept = err[first_upd:]
    kept_pes = pes[first_frame:]
    finite = bool(np.all(np.isfinite(err)) and np.all(np.isfinite(u)))
    max_err = float(np.max(np.abs(kept))) if finite else math.inf
    status = "ok"
    if not finite or max_err > diverge_tracks * tr:
        status = "diverged"
    elif engine_status == STATUS_SATURATED:
        status = "saturated"
    peak_u = np.array([float(np.max(np.abs(u))) if finite else math.inf])
    rms_u = np.array([math.sqrt(float(np.mean(u[first_upd:] ** 2))) if finite else math.nan])
    return RecordStats(status, float(np.var(kept)) if finite else math.nan,
                       float(np.var(kept_pes)) if finite else math.nan, max_err, peak_u, rms_u, 0.0, kept_pes)
