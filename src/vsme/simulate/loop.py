"""The seek loop, written once over the lane type: both engines run it.

:func:`seek_loop` runs a queue of seeks through the lanes of a state block. Its state
arrays are 2-D blocks ``(rows, LANES)`` in the lane engine (:mod:`vsme.simulate.lanes`:
every per-seek value an LLVM vector, every operation one packed instruction across the
lanes) and 1-D arrays ``(rows,)`` in the scalar engine (:mod:`vsme.simulate.kernel`: one
lane, plain floats); numba compiles the same source for each (:mod:`vsme._simd`). What a
seek does is written here once: the measurement (PES noise, ADC), the reference, the
controller update, the input delay, the plant period, the streaming metrics, the status
(:class:`~vsme.simulate.status.SeekStatus`), trajectories, a tabulated reference and the
excitations, and the hand-over of a lane to the next seek of the queue.

A frame (``r`` control updates) is the unit of the hand-over: at a frame start a lane
whose seek has ended writes its metrics and takes the next seek of the queue, and the
frame's noise is drawn for every lane at once. Each per-seek value lives in a row of the
block ``F`` (read where it is used, written where it changes); on a block a row's
address is a constant offset from the block's base (:func:`~vsme._simd.lane_get`), so
the rows cost loads and stores the core overlaps with the arithmetic, where values held
across a frame in locals spill (about 32 live values of 16 lanes do not fit 32 vector
registers, and measured 15-38 % slower). The controller's step, the modal plant
period and its friction helpers are inlined (on one lane the plant period's inlining
alone saves about a tenth of the time; a block runs fewer instructions). Per-seek
branches are selects (:func:`~vsme._simd.where`): a lane whose seek diverged, or ended,
is masked to the end of its frame, so it changes no metric, and every lane computes bit
for bit what one seek alone computes, whatever the lane, the block and the seeks beside
it (``tests/test_lanes.py``).

Per-seek values at different update counts (a tabulated reference, the excitations,
trajectory rows) are read and written lane by lane through scratch rows of ``F``; only
batches that have them pay for it (branches on shared parameters).
"""

from __future__ import annotations

import math
import types

import numba
import numpy as np
from numba.extending import overload

from .. import _jit as _numba_setup  # noqa: F401  (the cache directory, before any njit(cache=True))
from .._simd import (
    cell,
    clear_lane,
    lane_any,
    lane_count,
    lane_finite,
    lane_floor_int,
    lane_get,
    lane_not,
    lane_put,
    lane_zero,
    set_cell,
    where,
)
from ..plant.kernels import advance_period, advance_period_modal, slip_force, slip_update
from ..runtime.kernel import reference_acceleration, reference_state, step
from ..runtime.params import HDR, P_LAG, S_HDR, S_MODE, S_RU_NEXT, S_RU_NOW, S_V, S_ZHAT
from .packing import write_metrics
from .rng import STREAM_NOISE
from .rng_kernels import key_nb, normal_pair_nb, normal_pairs_lanes
from .status import STATUS_DIVERGED, STATUS_OK, STATUS_SATURATED

__all__ = ["seek_loop", "NF"]

# rows of the per-lane block F: the seek's parameters, its position in time, the
# reference, the noise of the frame, the streaming metrics, and scratch rows for the
# lane-by-lane reads and writes
(F_DIST, F_TSEEK, F_NUPD, F_GAIN, F_FSCALE, F_DLEVEL, F_BIAS, F_DIVLIM, F_OFFT0, F_OFFT1, F_J, F_ACTIVE, F_YMEAS,
 F_RPN, F_RVN, F_ZP, F_ZT, F_STATUS, F_EPOS, F_SETTLE_T, F_IN_SINCE, F_SETTLED, F_NAFTER, F_S2AFTER, F_PKAFTER,
 F_S2EST, F_PKU, F_PKZ, F_OFFPK, F_FINE_SINCE, F_FINE_T, F_PES, F_FR, F_T0, F_T1, F_T2) = range(36)
#: Rows of the per-lane block ``F``.
NF = 36
# the status codes as the float64 rows of F hold them
_OK, _SATURATED, _DIVERGED = float(STATUS_OK), float(STATUS_SATURATED), float(STATUS_DIVERGED)


# The controller's step and the modal plant period, inlined into the loop: the same
# source as the kernels users call (their ``py_func``), compiled into the loop's own code
# (a call saves and restores every live floating-point register: no x86-64 register
# survives a call). One lane runs about a quarter faster than the scalar engine's loop
# before it; a block runs the same instructions as with calls, or fewer.
def _inlined(kernel, **helpers):
    """``kernel``'s source compiled to inline where it is called, with its own helpers
    (``helpers``: name -> function) inlined the same way. (numba inlines a function
    marked ``inline="always"`` into its caller, but not, in turn, the helpers that the
    inlined body calls: left alone, the friction update stayed a call inside the
    inlined plant period, its arrays passed on the stack, twice a period.)"""
    g = dict(kernel.py_func.__globals__)
    for name, fn in helpers.items():
        g[name] = numba.njit(inline="always")(fn)
    return numba.njit(inline="always")(types.FunctionType(kernel.py_func.__code__, g, kernel.py_func.__name__))


_step = _inlined(step)
_modal_period = _inlined(advance_period_modal, slip_update=slip_update, slip_force=slip_force)


@numba.njit(cache=True, nogil=True, inline="always")
def _python_controller(cp, cs, i, y, rp, rv, rpn, rvn, j, dist, gain, ref_tab):  # noqa: ARG001  # pragma: no cover
    """The loop's controller update: the Python kernel :func:`~vsme.runtime.kernel.step`
    (``j``, ``dist``, ``gain`` (the seek's VCM gain factor, which its calibration
    measures) and ``ref_tab`` are for a compiled C controller,
    :func:`vsme.simulate.kernel.engine`)."""
    return _step(cp, cs, i, y, rp, rv, rpn, rvn)


#: The controller update :func:`seek_loop` calls; :func:`vsme.simulate.kernel.engine`
#: compiles the loop with another (a C controller, one lane).
_controller_update = _python_controller


# ----------------------------------------------------------------------------- lane-generic pieces
def _frame_noise(keys, frames, W, F):  # pragma: no cover - numba only
    raise NotImplementedError


@overload(_frame_noise, strict=False)
def _frame_noise_ol(keys, frames, W, F):
    """Pair ``frames[l]`` of the noise stream ``keys[l]`` of every lane into rows F_ZP (the
    cosine, PES noise) and F_ZT (the sine, torque noise)."""
    if F.ndim == 2:
        return lambda keys, frames, W, F: normal_pairs_lanes(keys, frames, W, F, F_ZP, F_ZT)

    def impl(keys, frames, W, F):
        zp, zt = normal_pair_nb(keys[0], frames[0])
        F[F_ZP] = zp
        F[F_ZT] = zt
    return impl


def _dense_period(X, SL, u_early, u_late, gain, dist_a, Ad, Bd, nsteps, slip_k, slip_cap, fscale, viscous,
                  work):  # pragma: no cover - numba only
    raise NotImplementedError


@overload(_dense_period, strict=False)
def _dense_period_ol(X, SL, u_early, u_late, gain, dist_a, Ad, Bd, nsteps, slip_k, slip_cap, fscale, viscous, work):
    """One control period of a drive that is not in modal form: the dense kernel on one
    lane; never on a block (the lane engine runs modal-form drives only,
    :func:`vsme.simulate.lanes.supports`), where it is a no-op. (A call, not inlined: a
    drive in modal form never takes it, and inlining it costs the modal loop about a
    fifth of its time on one lane.)"""
    if X.ndim == 2:
        return lambda X, SL, u_early, u_late, gain, dist_a, Ad, Bd, nsteps, slip_k, slip_cap, fscale, viscous, work: \
            lane_zero(X)

    def impl(X, SL, u_early, u_late, gain, dist_a, Ad, Bd, nsteps, slip_k, slip_cap, fscale, viscous, work):
        return advance_period(X, SL, u_early, u_late, gain, dist_a, Ad, Bd, nsteps, slip_k, slip_cap, fscale, viscous,
                              work, False)
    return impl


def _update_index(jj):  # pragma: no cover - numba only
    raise NotImplementedError


@overload(_update_index, strict=False)
def _update_index_ol(jj):
    """The update count as the controller update takes it: an integer for one lane (a C
    controller reads it), the lanes themselves for a block (the Python controller does
    not read it)."""
    if isinstance(jj, numba.types.Float):
        return lambda jj: int(jj)
    return lambda jj: jj


@numba.njit(cache=True, nogil=True, inline="always")
def _take(F, tab, col, idx, nl):  # pragma: no cover - compiled
    """``tab[idx, col]`` per lane, 0.0 where ``idx`` (float lanes of whole numbers) is
    outside the table (an idle lane's)."""
    lane_put(F, F_T0, idx)
    for lane in range(nl):
        k = int(cell(F, F_T0, lane))
        set_cell(F, F_T1, lane, tab[k, col] if 0 <= k < tab.shape[0] else 0.0)
    return lane_get(F, F_T1)


@numba.njit(cache=True, nogil=True, inline="always")
def _take1(F, arr, idx, nl):  # pragma: no cover - compiled
    """``arr[idx]`` per lane, 0.0 where ``idx`` (float lanes of whole numbers) is outside ``arr``."""
    lane_put(F, F_T0, idx)
    for lane in range(nl):
        k = int(cell(F, F_T0, lane))
        set_cell(F, F_T1, lane, arr[k] if 0 <= k < arr.shape[0] else 0.0)
    return lane_get(F, F_T1)


@numba.njit(cache=True, nogil=True, inline="always")
def _record(F, rec, rec_row, nl, ch, v):  # pragma: no cover - compiled
    """Channel ``ch`` of update ``F_T2`` (set by the caller) of each recorded lane's
    trajectory, where row ``F_T0`` (the mask ``act``, set by the caller) is 1."""
    lane_put(F, F_T1, v)
    for lane in range(nl):
        row = rec_row[lane]
        if row >= 0 and cell(F, F_T0, lane) != 0.0:
            rec[row, int(cell(F, F_T2, lane)), ch] = cell(F, F_T1, lane)


@numba.njit(cache=True, nogil=True)
def _load(F, X, SL, CS, lane, b, batch, plant, loop):  # pragma: no cover - compiled
    """Start seek ``b`` of the batch in ``lane``: zero states, the initial values of a seek."""
    _idle(F, X, SL, CS, lane)
    track_rad = plant.track_rad
    dist = batch.distance_rad[b]
    tseek = batch.seek_time_s[b]
    set_cell(F, F_DIST, lane, dist)
    set_cell(F, F_TSEEK, lane, tseek)
    set_cell(F, F_NUPD, lane, batch.n_updates[b])
    set_cell(F, F_GAIN, lane, batch.gain[b])
    set_cell(F, F_FSCALE, lane, batch.friction_scale[b])
    set_cell(F, F_DLEVEL, lane, batch.noise_level[b])
    set_cell(F, F_BIAS, lane, plant.bias_a)
    set_cell(F, F_DIVLIM, lane, loop.diverge_tracks * track_rad + abs(dist))
    off_t0 = tseek + loop.off_track_timeout_s  # deadline: the fine hold must have begun by then
    set_cell(F, F_OFFT0, lane, off_t0)
    set_cell(F, F_OFFT1, lane, off_t0 + loop.off_track_hold_s)
    set_cell(F, F_ACTIVE, lane, 1.0 if batch.n_updates[b] > 0 else 0.0)
    rpn, rvn = reference_state(0.0, dist, tseek)
    set_cell(F, F_RPN, lane, rpn)
    set_cell(F, F_RVN, lane, rvn)
    set_cell(F, F_SETTLE_T, lane, math.inf)
    set_cell(F, F_IN_SINCE, lane, -1.0)
    set_cell(F, F_FINE_SINCE, lane, -1.0)
    set_cell(F, F_FINE_T, lane, math.inf)


@numba.njit(cache=True, nogil=True)
def _idle(F, X, SL, CS, lane):  # pragma: no cover - compiled
    """Park ``lane``: every state and input zero (it then stays exactly zero, masked)."""
    clear_lane(X, lane)
    clear_lane(SL, lane)
    clear_lane(CS, lane)
    clear_lane(F, lane)


@numba.njit(cache=True, nogil=True)
def _finish(F, lane, b, out, track_rad):  # pragma: no cover - compiled
    """The metrics of the seek that ran in ``lane`` (:func:`~vsme.simulate.packing.write_metrics`)."""
    write_metrics(out, b, int(cell(F, F_STATUS, lane)), cell(F, F_SETTLED, lane) != 0.0, cell(F, F_SETTLE_T, lane),
                  cell(F, F_FINE_T, lane), cell(F, F_OFFT0, lane), int(cell(F, F_NAFTER, lane)),
                  cell(F, F_PKAFTER, lane), cell(F, F_S2AFTER, lane), cell(F, F_S2EST, lane),
                  int(cell(F, F_NUPD, lane)), cell(F, F_PKU, lane), cell(F, F_EPOS, lane), cell(F, F_TSEEK, lane),
                  cell(F, F_PKZ, lane), cell(F, F_OFFPK, lane), track_rad)


@numba.njit(cache=True, nogil=True, inline="always")
def _bookkeeping(F, t, ae, act, loop, track_rad):  # pragma: no cover - compiled
    """The settle and seek-failure metrics of one update, per lane (selects), for the
    lanes ``act`` still running. Settle (paper Sec. 3.2): inside the window from
    ``settle_t`` to the end of the record, for at least the hold time; leaving the window
    after settling undoes it (the PES totals while settled start again)."""
    was = lane_get(F, F_SETTLED) != 0.0
    inwin = ae <= loop.settle_window_tracks * track_rad
    a_in = act & inwin
    in_since = lane_get(F, F_IN_SINCE)
    in_since = where(a_in & (in_since < 0.0), t, in_since)
    newly = a_in & lane_not(was) & (t - in_since >= loop.settle_hold_s)
    lane_put(F, F_SETTLE_T, where(newly, in_since, lane_get(F, F_SETTLE_T)))
    a_out = act & lane_not(inwin)
    lane_put(F, F_IN_SINCE, where(a_out, -1.0, in_since))
    undo = a_out & was
    lane_put(F, F_SETTLED, where(newly, 1.0, where(undo, 0.0, lane_get(F, F_SETTLED))))
    lane_put(F, F_SETTLE_T, where(undo, math.inf, lane_get(F, F_SETTLE_T)))
    both = act & was & lane_not(undo)  # settled before and after this update
    pes = lane_get(F, F_PES)  # (y_meas - target) / track, computed when the measurement is
    apes = abs(pes)
    pk = where(undo, 0.0, lane_get(F, F_PKAFTER))
    lane_put(F, F_PKAFTER, where(both & (apes > pk), apes, pk))
    s2 = where(undo, 0.0, lane_get(F, F_S2AFTER))
    lane_put(F, F_S2AFTER, where(both, s2 + pes * pes, s2))
    na = where(undo, 0.0, lane_get(F, F_NAFTER))
    lane_put(F, F_NAFTER, where(both, na + 1.0, na))
    # seek failure test (paper Sec. 3.2): after the seek mode the head must be held within
    # +-window for the hold time, that hold beginning no later than the deadline
    # (both parts change nothing when no lane is concerned: a branch for the whole block)
    fine_t = lane_get(F, F_FINE_T)
    c = act & (t >= lane_get(F, F_TSEEK)) & (fine_t == math.inf)
    if lane_any(c):
        inoff = ae <= loop.off_track_window_tracks * track_rad
        fine_since = lane_get(F, F_FINE_SINCE)
        fine_since = where(c & inoff & (fine_since < 0.0), t, fine_since)
        lane_put(F, F_FINE_T, where(c & inoff & (t - fine_since >= loop.off_track_hold_s), fine_since, fine_t))
        lane_put(F, F_FINE_SINCE, where(c & lane_not(inoff), -1.0, fine_since))
    late = act & (t >= lane_get(F, F_OFFT0)) & (t <= lane_get(F, F_OFFT1))
    if lane_any(late):
        off_pk = lane_get(F, F_OFFPK)
        lane_put(F, F_OFFPK, where(late & (ae > off_pk), ae, off_pk))


# ----------------------------------------------------------------------------- the loop
@numba.njit(cache=True, nogil=True)
def seek_loop(cp, plant, loop, batch, inputs, seed, outputs, order, X, SL, CS, HI, F, W, work):  # pragma: no cover
    """Run the seeks ``order`` (batch indices) through the lanes of one state block,
    handing a lane over at a frame start; metrics into ``outputs.metrics``, trajectories
    into ``outputs.trajectories``.

    Parameters
    ----------
    cp : ndarray
        The packed controller (:attr:`~vsme.simulate.system.SeekSystem.params`).
    plant, loop, batch, inputs, outputs : namedtuple
        :class:`~vsme.simulate.packing.Plant`, ``Loop``, ``Batch``, ``Inputs``, ``Outputs``.
    seed : uint64
        Seed of the counter-based noise.
    order : ndarray of int64
        The seeks of this block, in the order lanes take them.
    X, SL, CS, HI, F, W : ndarray, zero
        State of the lanes: the drive (n_p rows), the friction elements (N), the
        controller (``S_HDR + 2 n_c + 2`` notch sections, and a C controller's scratch),
        the DAC outputs of the input delay (d + 2), the
        seeks (:data:`NF`), the noise draw's scratch (3); 2-D ``(rows, LANES)`` for a
        lane block, 1-D for one lane.
    work : ndarray, shape (n_p,)
        Scratch of the dense plant kernel (one lane).
    """
    Cp, coef, nsteps, Ad, Bd, block2 = plant.C, plant.coef, plant.nsteps, plant.Ad, plant.Bd, plant.block2
    slip_k, slip_cap, viscous = plant.slip_k, plant.slip_cap, plant.viscous
    d, pes_lsb, pes_noise, torque_noise = plant.delay_periods, plant.pes_lsb_tracks, plant.pes_noise_tracks, \
        plant.torque_noise_a
    track_rad, kf, td = plant.track_rad, loop.vcm_gain, loop.model_delay_s
    n_c, r, Tm = loop.n_c, loop.r, loop.Tm
    ref_tab, exc_u, exc_y = inputs.reference, inputs.excitation_u, inputs.excitation_y
    out, rec = outputs.metrics, outputs.trajectories
    use_tab = ref_tab.shape[0] > 0
    n_exc_u = exc_u.shape[0]
    n_exc_y = exc_y.shape[0]
    n_p = Cp.shape[0]
    lag = cp[P_LAG] > 0.0 and n_c > 2  # the step reads the reference currents
    oC = HDR + n_c * n_c + n_c  # the output row C of the packed controller
    inv_tr = 1.0 / track_rad
    H = d + 2
    nl = lane_count(F)
    seek = np.full(nl, -1, dtype=np.int64)  # batch index of each lane's seek, -1: idle
    frame = np.zeros(nl, dtype=np.int64)  # frame of each lane's seek
    keys = np.zeros(nl, dtype=np.uint64)  # noise stream of each lane's seek
    rec_row = np.full(nl, -1, dtype=np.int64)  # trajectory row of each lane's seek, -1: none
    recording = False
    nxt = 0
    i = 0  # update of the frame
    hp = 0  # ring-buffer slot of this update's DAC output, (block update) % H
    while True:
        if i == 0:
            # frame start: hand the lanes over
            busy = 0
            for lane in range(nl):
                while cell(F, F_ACTIVE, lane) == 0.0 and (seek[lane] >= 0 or nxt < order.shape[0]):
                    if seek[lane] >= 0:
                        _finish(F, lane, seek[lane], out, track_rad)
                        seek[lane] = -1
                        rec_row[lane] = -1
                        _idle(F, X, SL, CS, lane)
                    if nxt < order.shape[0]:
                        b = order[nxt]
                        nxt += 1
                        _load(F, X, SL, CS, lane, b, batch, plant, loop)
                        seek[lane] = b
                        frame[lane] = 0
                        keys[lane] = key_nb(seed, batch.seek_id[b], STREAM_NOISE)
                        rec_row[lane] = outputs.rec_index[b]
                if seek[lane] >= 0:
                    busy += 1
            if busy == 0:
                break
            recording = False
            for lane in range(nl):
                recording = recording or rec_row[lane] >= 0
            # the frame's noise, every lane at once: normal pair k of its seek's stream at
            # its frame k, the cosine the PES noise, the sine the torque noise (an idle lane
            # draws too; its noise level is zero)
            _frame_noise(keys, frame, W, F)
        ypos = lane_zero(X)
        for q in range(n_p):
            ypos += Cp[q] * lane_get(X, q)
        if i == 0:
            # the measurement of the frame (its first update), held over the frame
            yt = ypos * inv_tr
            if pes_noise > 0.0:
                yt += pes_noise * lane_get(F, F_DLEVEL) * lane_get(F, F_ZP)
            if pes_lsb > 0.0:
                yt = lane_floor_int(yt / pes_lsb + 0.5) * pes_lsb
            y_meas = yt * track_rad
            if n_exc_y > 0:
                for lane in range(nl):
                    set_cell(F, F_T2, lane, float(frame[lane]))
                kk = lane_get(F, F_T2)
                y_meas = where(kk < float(n_exc_y), y_meas + _take1(F, exc_y, kk, nl), y_meas)
            lane_put(F, F_YMEAS, y_meas)
            lane_put(F, F_PES, (y_meas - lane_get(F, F_DIST)) / track_rad)  # while settled, against the target
        y_meas = lane_get(F, F_YMEAS)
        jj = lane_get(F, F_J)
        t = jj * Tm
        dist = lane_get(F, F_DIST)
        tseek = lane_get(F, F_TSEEK)
        if use_tab:
            rp = _take(F, ref_tab, 0, jj, nl)
            rv = _take(F, ref_tab, 1, jj, nl)
            rpn = _take(F, ref_tab, 0, jj + 1.0, nl)
            rvn = _take(F, ref_tab, 1, jj + 1.0, nl)
            target = rp  # tracking: the metrics measure the error to the reference
            lane_put(CS, S_MODE, lane_zero(X))
        else:
            rp = lane_get(F, F_RPN)
            rv = lane_get(F, F_RVN)
            rpn, rvn = reference_state(t + Tm, dist, tseek)
            lane_put(F, F_RPN, rpn)
            lane_put(F, F_RVN, rvn)
            target = dist
            lane_put(CS, S_MODE, where(t < tseek, 1.0, 0.0))  # seek mode while the reference moves
            if lag:
                # reference currents of a design with modelled delay: the input the delayed
                # nominal plant needs, u_ref(i) = a_ref(t_i + Td + Tm / 2) / Kf
                lane_put(CS, S_RU_NOW, reference_acceleration(t - Tm + td + 0.5 * Tm, dist, tseek) / kf)
                lane_put(CS, S_RU_NEXT, reference_acceleration(t + td + 0.5 * Tm, dist, tseek) / kf)
        u, sat = _controller_update(cp, CS, i, y_meas, rp, rv, rpn, rvn, _update_index(jj), dist,
                                    lane_get(F, F_GAIN), ref_tab)
        act = lane_get(F, F_ACTIVE) != 0.0
        status = lane_get(F, F_STATUS)
        status = where(act & sat & (status == _OK), _SATURATED, status)
        broke = act & lane_not(lane_finite(u))
        status = where(broke, _DIVERGED, status)
        act = act & lane_not(broke)
        au = abs(u)
        pk_u = lane_get(F, F_PKU)
        lane_put(F, F_PKU, where(act & (au > pk_u), au, pk_u))
        # estimation error of the current estimate (head position vs C xhat)
        est = lane_zero(X)
        for q in range(n_c):
            est += cp[oC + q] * lane_get(CS, S_HDR + n_c + q)
        ee = (ypos - est) * inv_tr
        s2 = lane_get(F, F_S2EST)
        lane_put(F, F_S2EST, where(act, s2 + ee * ee, s2))
        z = abs(lane_get(CS, S_ZHAT))
        pk_z = lane_get(F, F_PKZ)
        lane_put(F, F_PKZ, where(act & (z > pk_z), z, pk_z))
        # metrics on the true head position at this update
        e = ypos - target
        ae = abs(e)
        lane_put(F, F_EPOS, where(act, e, lane_get(F, F_EPOS)))
        broke = act & ((ae > lane_get(F, F_DIVLIM)) | lane_not(lane_finite(ae)))
        lane_put(F, F_STATUS, where(broke, _DIVERGED, status))
        act = act & lane_not(broke)
        if use_tab:
            lane_put(F, F_PES, (y_meas - target) / track_rad)
        _bookkeeping(F, t, ae, act, loop, track_rad)
        u_plant = u
        if n_exc_u > 0:
            u_plant = where(jj < float(n_exc_u), u + _take1(F, exc_u, jj, nl), u)
        if recording:
            lane_put(F, F_T2, jj)
            lane_put(F, F_T0, where(act, 1.0, 0.0))
            _record(F, rec, rec_row, nl, 0, t)
            _record(F, rec, rec_row, nl, 1, ypos / track_rad)
            _record(F, rec, rec_row, nl, 2, rp / track_rad)
            _record(F, rec, rec_row, nl, 3, y_meas / track_rad)
            _record(F, rec, rec_row, nl, 4, ee)
            _record(F, rec, rec_row, nl, 5, lane_get(CS, S_ZHAT))
            _record(F, rec, rec_row, nl, 6, u)
            _record(F, rec, rec_row, nl, 7, lane_get(CS, S_V))
            _record(F, rec, rec_row, nl, 8, lane_get(F, F_FR))
            _record(F, rec, rec_row, nl, 9, u_plant)
        # input delay: u(j) reaches the plant Td = d Tm + tau later
        lane_put(HI, hp, u_plant)
        il = hp - d
        if il < 0:
            il += H
        ie = il - 1
        if ie < 0:
            ie += H
        u_late = where(jj - d >= 0.0, lane_get(HI, il), 0.0)
        u_early = where(jj - d - 1 >= 0.0, lane_get(HI, ie), 0.0)
        hp += 1
        if hp == H:
            hp = 0
        # torque noise held over the frame (an idle lane has no bias, no noise, no input)
        dist_a = lane_get(F, F_BIAS) + torque_noise * lane_get(F, F_DLEVEL) * lane_get(F, F_ZT)
        if block2:
            fr = _modal_period(X, SL, u_early, u_late, lane_get(F, F_GAIN), dist_a, coef, nsteps, slip_k, slip_cap,
                               lane_get(F, F_FSCALE), viscous)
        else:
            fr = _dense_period(X, SL, u_early, u_late, lane_get(F, F_GAIN), dist_a, Ad, Bd, nsteps, slip_k, slip_cap,
                               lane_get(F, F_FSCALE), viscous, work)
        if recording:
            lane_put(F, F_FR, fr)  # the friction of this period: channel 8 at the next update
        jj = jj + 1.0
        lane_put(F, F_J, jj)
        lane_put(F, F_ACTIVE, where(act & (jj < lane_get(F, F_NUPD)), 1.0, 0.0))
        i += 1
        if i == r:
            i = 0
            for lane in range(nl):
                frame[lane] += 1
