"""What both seek engines read and write: the packed system, the batch, the metrics row.

The scalar engine (:mod:`vsme.simulate.kernel`) and the lane engine
(:mod:`vsme.simulate.lanes`) take the same inputs and give the same outputs, bit for
bit; this module holds what they share, below both of them:

* the namedtuples the kernels are called with, :class:`Plant`, :class:`Loop`,
  :class:`Batch`, :class:`Inputs` and :class:`Outputs`, and :func:`pack` and
  :func:`make_batch` that fill them from a :class:`~vsme.simulate.system.SeekSystem`
  and a :class:`~vsme.simulate.spec.SeekSpec`;
* the per-seek metrics, :data:`METRICS` (the columns of the metrics array, ``M_*``
  their indices), and :func:`write_metrics`, the numba helper that writes a finished
  seek's row (its ``status`` a :class:`~vsme.simulate.status.SeekStatus` code);
* the trajectory channels, :data:`CHANNELS`.

Importing this module loads numba (``write_metrics`` is compiled on first use).
"""

from __future__ import annotations

import math
from collections import namedtuple
from typing import TYPE_CHECKING, Any

import numba
import numpy as np
from numpy.typing import NDArray

from .. import _jit as _numba_setup  # noqa: F401  (the cache directory, before any njit(cache=True))
from .status import STATUS_DIVERGED, STATUS_UNSETTLED

if TYPE_CHECKING:
    from .spec import SeekSpec
    from .system import SeekSystem

__all__ = ["pack", "make_batch", "write_metrics", "Plant", "Loop", "Batch", "Inputs", "Outputs", "METRICS",
           "CHANNELS"]

#: Per-seek metrics, the columns of the metrics array (B, len(METRICS)) in order; their
#: indices are ``M_SETTLE``, ``M_OFF``, ... ``M_FINE``. ``status`` is a
#: :class:`~vsme.simulate.status.SeekStatus` code (held as float64 in the array).
METRICS = (
    "settle_time_s",
    "off_track",
    "peak_pes_after_settle_tracks",
    "rms_pes_after_settle_tracks",
    "rms_estimation_error_tracks",
    "peak_current_a",
    "status",
    "final_error_tracks",
    "seek_time_s",
    "peak_abs_zhat_a",
    "off_track_peak_tracks",
    "fine_settle_time_s",
)
M_SETTLE, M_OFF, M_PKPES, M_RMSPES, M_RMSEST, M_PKU, M_STATUS, M_FINAL, M_TSEEK, M_PKZ, M_OFFPK, M_FINE = range(12)
#: Channels of a recorded trajectory (rows, n, NCH), one value per control update.
CHANNELS = ("t_s", "position_tracks", "reference_tracks", "pes_tracks", "estimation_error_tracks", "zhat_a",
            "current_a", "v_a", "friction_a", "plant_current_a")
NCH = len(CHANNELS)

#: The simulated drive, discretised (:class:`~vsme.simulate.plan.SubstepPlan`) and its
#: scalars: sub-step matrices ``Ad`` (2, n_p, n_p), ``Bd`` (2, n_p), ``nsteps`` (2,),
#: ``block2`` and ``coef`` (2, n_p // 2, 6) of the modal form, output row ``C`` (n_p,),
#: whole periods of delay ``delay_periods``, friction ``slip_k``/``slip_cap`` (N,) and
#: ``viscous`` (A/(rad/s)), ``bias_a`` (A), PES ADC step and noise (tracks), torque
#: noise (A), ``track_rad`` (rad).
Plant = namedtuple("Plant", ["Ad", "Bd", "nsteps", "block2", "coef", "C", "delay_periods", "slip_k", "slip_cap",
                             "viscous", "bias_a", "pes_lsb_tracks", "pes_noise_tracks", "torque_noise_a", "track_rad"])
#: The loop: controller order ``n_c``, ``r``, ``Tm`` (s), the ``[seek]`` metrics, and
#: for a design with modelled delay the delay ``model_delay_s`` (s) and the nominal
#: ``vcm_gain`` (rad/(s^2 A)) that give the reference currents of its lag state.
Loop = namedtuple("Loop", ["n_c", "r", "Tm", "settle_window_tracks", "settle_hold_s", "off_track_window_tracks",
                           "off_track_timeout_s", "off_track_hold_s", "diverge_tracks", "model_delay_s", "vcm_gain"])
#: Per-seek arrays (length B): signed distance (rad), reference duration (s), control
#: updates, VCM gain factor, friction scale, noise level, seek id (uint64).
Batch = namedtuple("Batch", ["distance_rad", "seek_time_s", "n_updates", "gain", "friction_scale", "noise_level",
                             "seek_id"])
#: Tabulated inputs shared by the batch: ``reference`` (n_upd + 1, 2) or empty,
#: ``excitation_u`` (A per update), ``excitation_y`` (rad per frame).
Inputs = namedtuple("Inputs", ["reference", "excitation_u", "excitation_y"])
#: Outputs: ``metrics`` (B, len(METRICS)), ``trajectories`` (rows, n, NCH) and
#: ``rec_index`` (B,): trajectory row of each seek, -1 if not recorded.
Outputs = namedtuple("Outputs", ["metrics", "trajectories", "rec_index"])


@numba.njit(cache=True, nogil=True)
def write_metrics(out, b, status, settled, settle_t, fine_t, off_t0, n_after, pk_after, s2_after, s2_est, n_upd, pk_u,
                  e_pos, tseek, pk_z, off_pk, track_rad):  # pragma: no cover - compiled
    """Row ``b`` of ``out`` (the :data:`METRICS` columns) from a finished seek's streaming
    totals (the scalar and the lane engine).

    ``status`` is the :class:`~vsme.simulate.status.SeekStatus` code as the seek ended
    (``STATUS_OK``, ``STATUS_SATURATED`` or ``STATUS_DIVERGED``); ``STATUS_UNSETTLED`` is set
    here, for a seek that did not diverge and is not ``settled`` at the end of the record.
    ``n_after`` (int) updates and the sum ``s2_after`` and peak ``pk_after`` of the PES
    (tracks) while settled, ``s2_est`` the sum of squared estimation errors over ``n_upd``
    updates, errors in rad."""
    off = 1.0 if fine_t > off_t0 else 0.0
    if status != STATUS_DIVERGED and not settled:
        status = STATUS_UNSETTLED  # not inside the settle window (for the hold time) at the end of the record
    if status == STATUS_DIVERGED:
        out[b, M_SETTLE] = math.inf
        out[b, M_OFF] = 1.0
        out[b, M_FINE] = math.inf
    else:
        out[b, M_SETTLE] = settle_t
        out[b, M_OFF] = off
        out[b, M_FINE] = fine_t
    out[b, M_PKPES] = pk_after if n_after > 0 else math.inf
    out[b, M_RMSPES] = math.sqrt(s2_after / n_after) if n_after > 0 else math.inf
    out[b, M_RMSEST] = math.sqrt(s2_est / max(1, n_upd))
    out[b, M_PKU] = pk_u
    out[b, M_STATUS] = status
    out[b, M_FINAL] = e_pos / track_rad
    out[b, M_TSEEK] = tseek
    out[b, M_PKZ] = pk_z
    out[b, M_OFFPK] = off_pk / track_rad


def pack(system: SeekSystem) -> tuple[NDArray[np.float64], Any, Any]:
    """The packed controller, :class:`Plant` and :class:`Loop` of a system."""
    dm, st, mdl = system.drive, system.settings, system.design.model
    plan = system.plan
    slip_k, slip_cap, _, visc = dm.friction_arrays()
    plant = Plant(plan.Ad, plan.Bd, plan.nsteps, bool(plan.block2), plan.modal_coef, plan.C, int(plan.d),
                  slip_k, slip_cap, float(visc), float(dm.bias_current_a), float(dm.pes_lsb_tracks),
                  float(dm.pes_noise_tracks), float(dm.torque_noise_a), float(dm.track_rad))
    loop = Loop(int(mdl.n), int(mdl.r), float(mdl.Tm), float(st.settle_window_tracks), float(st.settle_hold_s),
                float(st.off_track_window_tracks), float(st.off_track_timeout_s), float(st.off_track_hold_s),
                float(st.diverge_tracks), float(mdl.delay_s), float(dm.vcm_gain))
    return system.params, plant, loop


def make_batch(system: SeekSystem, distance_rad: NDArray[np.float64], seek_time_s: NDArray[np.float64],
               n_updates: NDArray[np.int64], spec: SeekSpec) -> Any:
    """The :class:`Batch` of validated per-seek arrays: the drive's gain factor and
    friction scale multiply the seeks' own."""
    _, _, fscale0, _ = system.drive.friction_arrays()
    return Batch(
        np.ascontiguousarray(distance_rad, dtype=np.float64),
        np.ascontiguousarray(seek_time_s, dtype=np.float64),
        np.ascontiguousarray(n_updates, dtype=np.int64),
        spec.gain_factor * system.drive.gain_factor,
        spec.friction_scale * fscale0,
        spec.disturbance_level,
        spec.seek_id,
    )
