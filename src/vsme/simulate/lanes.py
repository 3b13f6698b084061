"""The lane engine: blocks of seeks advanced together in SIMD registers.

The scalar engine (:mod:`vsme.simulate.kernel`) runs one seek per core at a time. Here a
core advances a block of :data:`~vsme._simd.LANES` seeks together: every per-seek value
(plant and friction states, controller state, reference, noise, the streaming
metrics) is a row of a structure-of-arrays block ``(rows, LANES)``, and the very
kernels the scalar engine calls — the controller :func:`~vsme.runtime.kernel.step`,
the plant period :func:`~vsme.plant.kernels.advance_period_modal`, the reference
:func:`~vsme.runtime.kernel.reference_state` — run on whole rows, each operation one
packed instruction across the lanes (they are lane-generic, :mod:`vsme._simd`). The
engine's per-seek branches (PES and DAC quantisation, saturation, divergence, the
settle and off-track bookkeeping) are selects.

Lanes stay in step: every seek has a whole number of frames, so a lane whose seek ends
(or diverges, then masked until the frame ends) is refilled with the next seek of its
block's queue at the next frame start; a lane with nothing left idles, masked. The
random numbers (Box-Muller with vsme's own ``log`` and ``sincos``,
:mod:`vsme.simulate.rng`) are drawn for all lanes of a block at once, in SIMD registers,
bit for bit as the scalar engine draws them one seek at a time. Threads run blocks in parallel
(``prange``), each block its share of the batch, longest seeks first.

Every lane performs the scalar engine's operations in the same order (no fast-math,
no contraction), so every metric of every seek is bit for bit the scalar engine's,
whatever the batch, its order and the lane a seek lands in; ``tests/test_lanes.py``
proves it. The lane engine does not record trajectories and takes neither a tabulated
reference nor an excitation: :func:`vsme.simulate.seeks.simulate_seeks` runs those
batches on the scalar engine.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numba
import numpy as np
from numpy.typing import NDArray

from .. import _jit as _numba_setup  # noqa: F401  (the cache directory, before any njit(cache=True))
from .._simd import LANES, lane_any, lane_finite, lane_floor_int, lane_get, lane_not, lane_put, lane_zero, where
from ..plant.kernels import advance_period_modal
from ..runtime.kernel import reference_acceleration, reference_state, step
from ..runtime.params import HDR, P_LAG, P_NNOTCH, S_HDR, S_MODE, S_RU_NEXT, S_RU_NOW, S_ZHAT
from .packing import make_batch, pack, write_metrics
from .rng import STREAM_NOISE
from .rng_kernels import key_nb, normal_pairs_lanes
from .status import STATUS_DIVERGED, STATUS_OK, STATUS_SATURATED

if TYPE_CHECKING:
    from .spec import SeekSpec
    from .system import SeekSystem

__all__ = ["run_lanes", "run_lanes_kernel", "lane_groups", "supports", "LANES"]

# rows of the per-lane block F: the seek's parameters, its position in time, the
# reference, the noise of the frame and the streaming metrics of _one_seek
(F_DIST, F_TSEEK, F_NUPD, F_GAIN, F_FSCALE, F_DLEVEL, F_BIAS, F_DIVLIM, F_OFFT0, F_OFFT1, F_J, F_ACTIVE, F_YMEAS,
 F_RPN, F_RVN, F_ZP, F_ZT, F_STATUS, F_EPOS, F_SETTLE_T, F_IN_SINCE, F_SETTLED, F_NAFTER, F_S2AFTER, F_PKAFTER,
 F_S2EST, F_PKU, F_PKZ, F_OFFPK, F_FINE_SINCE, F_FINE_T, F_PES) = range(32)
NF = 32
# the status codes as the float64 rows of F hold them
_OK, _SATURATED, _DIVERGED = float(STATUS_OK), float(STATUS_SATURATED), float(STATUS_DIVERGED)


@numba.njit(cache=True, nogil=True)
def _idle(F, X, SL, CS, lane):  # pragma: no cover - compiled
    """Park ``lane``: every state and input zero (it then stays exactly zero, masked)."""
    X[:, lane] = 0.0
    SL[:, lane] = 0.0
    CS[:, lane] = 0.0
    F[:, lane] = 0.0


@numba.njit(cache=True, nogil=True)
def _load(F, X, SL, CS, lane, b, batch, plant, loop):  # pragma: no cover - compiled
    """Start seek ``b`` of the batch in ``lane``: zero states, the initial values of _one_seek."""
    _idle(F, X, SL, CS, lane)
    track_rad = plant.track_rad
    dist = batch.distance_rad[b]
    tseek = batch.seek_time_s[b]
    F[F_DIST, lane] = dist
    F[F_TSEEK, lane] = tseek
    F[F_NUPD, lane] = batch.n_updates[b]
    F[F_GAIN, lane] = batch.gain[b]
    F[F_FSCALE, lane] = batch.friction_scale[b]
    F[F_DLEVEL, lane] = batch.noise_level[b]
    F[F_BIAS, lane] = plant.bias_a
    F[F_DIVLIM, lane] = loop.diverge_tracks * track_rad + abs(dist)
    off_t0 = tseek + loop.off_track_timeout_s
    F[F_OFFT0, lane] = off_t0
    F[F_OFFT1, lane] = off_t0 + loop.off_track_hold_s
    F[F_ACTIVE, lane] = 1.0 if batch.n_updates[b] > 0 else 0.0
    rpn, rvn = reference_state(0.0, dist, tseek)
    F[F_RPN, lane] = rpn
    F[F_RVN, lane] = rvn
    F[F_SETTLE_T, lane] = math.inf
    F[F_IN_SINCE, lane] = -1.0
    F[F_FINE_SINCE, lane] = -1.0
    F[F_FINE_T, lane] = math.inf


@numba.njit(cache=True, nogil=True)
def _finish(F, lane, b, out, track_rad):  # pragma: no cover - compiled
    """The metrics of the seek that ran in ``lane`` (write_metrics, as the scalar engine writes them)."""
    write_metrics(out, b, int(F[F_STATUS, lane]), F[F_SETTLED, lane] != 0.0, F[F_SETTLE_T, lane], F[F_FINE_T, lane],
                  F[F_OFFT0, lane], int(F[F_NAFTER, lane]), F[F_PKAFTER, lane], F[F_S2AFTER, lane], F[F_S2EST, lane],
                  int(F[F_NUPD, lane]), F[F_PKU, lane], F[F_EPOS, lane], F[F_TSEEK, lane], F[F_PKZ, lane],
                  F[F_OFFPK, lane], track_rad)


@numba.njit(cache=True, nogil=True)
def _bookkeeping(F, t, ae, act, plant, loop):  # pragma: no cover - compiled
    """The settle and seek-failure metrics of one update, per lane (selects), for the
    lanes ``act`` still running: _one_seek's branches in the same order."""
    track_rad = plant.track_rad
    tseek = lane_get(F, F_TSEEK)
    # settle: inside the window from settle_t to the end of the record, for at least the
    # hold time; leaving the window after settling undoes it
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
    c = act & (t >= tseek) & (fine_t == math.inf)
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


@numba.njit(cache=True, nogil=True)
def _run_block(cp, plant, loop, batch, seed, out, order):  # pragma: no cover - compiled
    """Run the seeks ``order`` (batch indices) on one block of LANES lanes, refilling
    lanes at frame starts; metrics into ``out``."""
    coef, nsteps, Cp = plant.coef, plant.nsteps, plant.C
    d, slip_k, slip_cap, viscous = plant.delay_periods, plant.slip_k, plant.slip_cap, plant.viscous
    pes_lsb, pes_noise, torque_noise = plant.pes_lsb_tracks, plant.pes_noise_tracks, plant.torque_noise_a
    track_rad, kf, td = plant.track_rad, loop.vcm_gain, loop.model_delay_s
    n_c, r, Tm = loop.n_c, loop.r, loop.Tm
    n_p = Cp.shape[0]
    lag = cp[P_LAG] > 0.0 and n_c > 2  # the step reads the reference currents
    oC = HDR + n_c * n_c + n_c  # the output row C of the packed controller
    inv_tr = 1.0 / track_rad
    H = d + 2
    X = np.zeros((n_p, LANES))
    SL = np.zeros((slip_k.shape[0], LANES))
    CS = np.zeros((S_HDR + 2 * n_c + 2 * int(cp[P_NNOTCH]), LANES))
    HI = np.zeros((H, LANES))  # ring buffer of DAC outputs, slot (block update) % H
    F = np.zeros((NF, LANES))
    seek = np.full(LANES, -1, dtype=np.int64)  # batch index of each lane's seek, -1: idle
    frame = np.zeros(LANES, dtype=np.int64)
    key_noise = np.zeros(LANES, dtype=np.uint64)
    W = np.zeros((3, LANES))  # scratch of the noise draw
    nxt = 0
    i = 0
    hp = 0
    while True:
        if i == 0:
            busy = 0
            for lane in range(LANES):
                while F[F_ACTIVE, lane] == 0.0 and (seek[lane] >= 0 or nxt < order.shape[0]):
                    if seek[lane] >= 0:
                        _finish(F, lane, seek[lane], out, track_rad)
                        seek[lane] = -1
                        _idle(F, X, SL, CS, lane)
                    if nxt < order.shape[0]:
                        b = order[nxt]
                        nxt += 1
                        _load(F, X, SL, CS, lane, b, batch, plant, loop)
                        seek[lane] = b
                        frame[lane] = 0
                        key_noise[lane] = key_nb(seed, batch.seek_id[b], STREAM_NOISE)
                if seek[lane] >= 0:
                    busy += 1
            if busy == 0:
                break
            # noise of frame k of every lane at once: normal pair k of its seek's noise
            # stream, the cosine output the PES noise, the sine output the torque noise (an
            # idle lane draws too; its noise level is zero)
            normal_pairs_lanes(key_noise, frame, W, F, F_ZP, F_ZT)
        ypos = lane_zero(X)
        for q in range(n_p):
            ypos += Cp[q] * lane_get(X, q)
        if i == 0:
            yt = ypos * inv_tr
            if pes_noise > 0.0:
                yt += pes_noise * lane_get(F, F_DLEVEL) * lane_get(F, F_ZP)
            if pes_lsb > 0.0:
                yt = lane_floor_int(yt / pes_lsb + 0.5) * pes_lsb
            y_meas = yt * track_rad
            lane_put(F, F_YMEAS, y_meas)
            lane_put(F, F_PES, (y_meas - lane_get(F, F_DIST)) / track_rad)
        jj = lane_get(F, F_J)
        t = jj * Tm
        dist = lane_get(F, F_DIST)
        tseek = lane_get(F, F_TSEEK)
        rp = lane_get(F, F_RPN)
        rv = lane_get(F, F_RVN)
        rpn, rvn = reference_state(t + Tm, dist, tseek)
        lane_put(F, F_RPN, rpn)
        lane_put(F, F_RVN, rvn)
        lane_put(CS, S_MODE, where(t < tseek, 1.0, 0.0))  # seek mode while the reference moves
        if lag:
            lane_put(CS, S_RU_NOW, reference_acceleration(t - Tm + td + 0.5 * Tm, dist, tseek) / kf)
            lane_put(CS, S_RU_NEXT, reference_acceleration(t + td + 0.5 * Tm, dist, tseek) / kf)
        u, sat = step(cp, CS, i, lane_get(F, F_YMEAS), rp, rv, rpn, rvn)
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
        e_pos = ypos - dist
        ae = abs(e_pos)
        lane_put(F, F_EPOS, where(act, e_pos, lane_get(F, F_EPOS)))
        broke = act & ((ae > lane_get(F, F_DIVLIM)) | lane_not(lane_finite(ae)))
        lane_put(F, F_STATUS, where(broke, _DIVERGED, status))
        act = act & lane_not(broke)
        _bookkeeping(F, t, ae, act, plant, loop)
        # input delay: u(j) reaches the plant Td = d Tm + tau later
        lane_put(HI, hp, u)
        u_late = where(jj - d >= 0.0, lane_get(HI, (hp + H - d) % H), 0.0)
        u_early = where(jj - d - 1 >= 0.0, lane_get(HI, (hp + H - d - 1) % H), 0.0)
        hp = (hp + 1) % H
        # torque noise held over the frame (an idle lane has no bias, no noise, no input)
        dist_a = lane_get(F, F_BIAS) + torque_noise * lane_get(F, F_DLEVEL) * lane_get(F, F_ZT)
        advance_period_modal(X, SL, u_early, u_late, lane_get(F, F_GAIN), dist_a, coef, nsteps, slip_k, slip_cap,
                             lane_get(F, F_FSCALE), viscous)
        jj = jj + 1.0
        lane_put(F, F_J, jj)
        lane_put(F, F_ACTIVE, where(act & (jj < lane_get(F, F_NUPD)), 1.0, 0.0))
        i += 1
        if i == r:
            i = 0
            for lane in range(LANES):
                frame[lane] += 1


@numba.njit(cache=True, parallel=True, nogil=True)
def run_lanes_kernel(cp, plant, loop, batch, seed, metrics, order, bounds):  # pragma: no cover - compiled
    """Run lane blocks in parallel: block ``g`` runs the seeks ``order[bounds[g]:bounds[g + 1]]``
    (:class:`~vsme.simulate.packing.Plant`, :class:`~vsme.simulate.packing.Loop`,
    :class:`~vsme.simulate.packing.Batch`); metrics into ``metrics`` (B, len(METRICS))."""
    for g in numba.prange(bounds.shape[0] - 1):
        _run_block(cp, plant, loop, batch, seed, metrics, order[bounds[g] : bounds[g + 1]])


def lane_groups(n_updates: NDArray[np.int64], blocks: int) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Deal the seeks to ``blocks`` lane blocks, longest first, in turn.

    Returns
    -------
    order : ndarray of int64, shape (B,)
        Batch indices, block after block.
    bounds : ndarray of int64, shape (blocks + 1,)
        Block ``g`` runs ``order[bounds[g]:bounds[g + 1]]``.
    """
    B = int(n_updates.shape[0])
    blocks = max(1, min(int(blocks), -(-B // LANES)))
    by_length = np.argsort(-np.asarray(n_updates, dtype=np.int64), kind="stable")
    parts = [by_length[g::blocks] for g in range(blocks)]
    bounds = np.zeros(blocks + 1, dtype=np.int64)
    bounds[1:] = np.cumsum([p.size for p in parts])
    return np.concatenate(parts).astype(np.int64), bounds


def supports(system: SeekSystem) -> bool:
    """The lane engine runs this system: a modal-form drive (the sub-step matrices block
    diagonal, :attr:`~vsme.simulate.plan.SubstepPlan.block2`)."""
    return bool(system.plan.block2)


def run_lanes(system: SeekSystem, distance_rad: NDArray[np.float64], seek_time_s: NDArray[np.float64],
              n_updates: NDArray[np.int64], spec: SeekSpec, seed: int, metrics: NDArray[np.float64]) -> None:
    """Pack a validated batch (:func:`vsme.simulate.seeks.simulate_seeks`) and run the lane
    kernel: one lane block per numba thread."""
    cp, plant, loop = pack(system)
    batch = make_batch(system, distance_rad, seek_time_s, n_updates, spec)
    order, bounds = lane_groups(batch.n_updates, numba.get_num_threads())
    run_lanes_kernel(cp, plant, loop, batch, np.uint64(seed), metrics, order, bounds)
