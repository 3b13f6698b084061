"""The batched seek kernel (numba): many independent seeks of the closed loop.

Each seek runs the drive (exact ZOH sub-steps, delay, friction), the PES
measurement (noise, ADC) and the controller's :func:`vsme.runtime.kernel.step`, and
keeps only streaming metrics (O(1) memory per seek) plus, optionally, a trajectory.
Seeks run in parallel (``prange``); each draws its random numbers from counters
keyed by ``(seed, seek_id)``, so results do not depend on batch composition.

The kernel's inputs and its metrics row (:mod:`vsme.simulate.packing`) and the status
codes (:mod:`vsme.simulate.status`) are shared with the lane engine and live below both.
"""

from __future__ import annotations

import math
import types
from typing import TYPE_CHECKING, Any

import numba
import numpy as np
from numpy.typing import NDArray

from .. import _jit as _numba_setup  # noqa: F401  (the cache directory, before any njit(cache=True))
from ..plant.kernels import advance_period, advance_period_modal
from ..runtime.kernel import reference_acceleration, reference_state, step
from ..runtime.params import HDR, P_NNOTCH, S_HDR, S_MODE, S_RU_NEXT, S_RU_NOW, S_V, S_ZHAT
from .packing import CHANNELS as CHANNELS
from .packing import METRICS as METRICS
from .packing import Batch as Batch
from .packing import Inputs, Outputs, make_batch, pack, write_metrics
from .packing import Loop as Loop
from .packing import Plant as Plant
from .rng import STREAM_NOISE
from .rng_kernels import key_nb, normal_pair_nb
from .status import STATUS_DIVERGED, STATUS_OK, STATUS_SATURATED

if TYPE_CHECKING:
    from .spec import SeekSpec
    from .system import SeekSystem

# Batch, Loop, Plant, CHANNELS and METRICS (the engines' shared layout) and the status codes
# are defined in .packing and .status (documented there), and importable from here as before
__all__ = ["run_batch", "run_batch_kernel", "engine"]


@numba.njit(cache=True, nogil=True, inline="always")
def _python_controller(cp, cs, i, y, rp, rv, rpn, rvn, j, dist, gain, ref_tab):  # noqa: ARG001  # pragma: no cover
    """The engine's controller update: the Python kernel :func:`~vsme.runtime.kernel.step`
    (``j``, ``dist``, ``gain`` (the seek's VCM gain factor, which its calibration
    measures) and ``ref_tab`` are for a compiled C controller, :func:`engine`)."""
    return step(cp, cs, i, y, rp, rv, rpn, rvn)


#: The controller update :func:`_one_seek` calls, and the float64 slots it needs after
#: the Python controller's state; :func:`engine` compiles the loop with others.
_controller_update = _python_controller
_CONTROLLER_SCRATCH = 0


@numba.njit(cache=True, nogil=True)
def _one_seek(b, cp, plant, loop, batch, inputs, seed, outputs):  # pragma: no cover - compiled
    """Seek ``b`` of the batch: metrics into ``outputs.metrics[b]``."""
    Ad, Bd, nsteps, block2, coef, Cp = plant.Ad, plant.Bd, plant.nsteps, plant.block2, plant.coef, plant.C
    d, slip_k, slip_cap, viscous, bias = plant.delay_periods, plant.slip_k, plant.slip_cap, plant.viscous, plant.bias_a
    pes_lsb, pes_noise, torque_noise = plant.pes_lsb_tracks, plant.pes_noise_tracks, plant.torque_noise_a
    track_rad, kf, td = plant.track_rad, loop.vcm_gain, loop.model_delay_s
    n_c, r, Tm = loop.n_c, loop.r, loop.Tm
    dist, tseek, n_upd = batch.distance_rad[b], batch.seek_time_s[b], batch.n_updates[b]
    gain, fscale, dlevel, seek_id = batch.gain[b], batch.friction_scale[b], batch.noise_level[b], batch.seek_id[b]
    ref_tab, exc_u, exc_y = inputs.reference, inputs.excitation_u, inputs.excitation_y
    out, rec, rec_row = outputs.metrics, outputs.trajectories, outputs.rec_index[b]
    n_p = Cp.shape[0]
    use_tab = ref_tab.shape[0] > 0
    n_exc_u = exc_u.shape[0]
    n_exc_y = exc_y.shape[0]
    x = np.zeros(n_p)
    work = np.empty(n_p)
    slip = np.zeros(slip_k.shape[0])
    cs = np.zeros(S_HDR + 2 * n_c + 2 * int(cp[P_NNOTCH]) + _CONTROLLER_SCRATCH)
    hist = np.zeros(d + 2)  # ring buffer of DAC outputs: hist[j % (d+2)] = u(j)
    H = d + 2
    key_noise = key_nb(seed, seek_id, STREAM_NOISE)
    settle_win = loop.settle_window_tracks * track_rad
    hold = loop.settle_hold_s
    off_win = loop.off_track_window_tracks * track_rad
    off_hold = loop.off_track_hold_s
    off_t0 = tseek + loop.off_track_timeout_s  # deadline: the fine hold must have begun by then
    off_t1 = off_t0 + off_hold
    fine_since = -1.0
    fine_t = math.inf
    div_lim = loop.diverge_tracks * track_rad + abs(dist)
    target = dist
    settle_t = math.inf
    in_since = -1.0
    settled = False
    n_after = 0
    s2_after = 0.0
    pk_after = 0.0
    s2_est = 0.0
    pk_u = 0.0
    pk_z = 0.0
    off_pk = 0.0
    status = STATUS_OK
    y_meas = 0.0
    fr = 0.0
    e_pos = 0.0
    inv_tr = 1.0 / track_rad
    i = 0  # intra-frame index j % r, kept incrementally (no integer division in the loop)
    k = 0  # frame index j // r
    hp = 0  # ring-buffer slot of u(j)
    rpn, rvn = reference_state(0.0, dist, tseek)
    zp = zt = 0.0
    for j in range(n_upd):
        t = j * Tm
        ypos = 0.0
        for col in range(n_p):
            ypos += Cp[col] * x[col]
        if i == 0:
            # noise of frame k: normal pair k of the seek's noise stream, the cosine
            # output the PES noise, the sine output the torque noise
            zp, zt = normal_pair_nb(key_noise, k)
            yt = ypos * inv_tr
            if pes_noise > 0.0:
                yt += pes_noise * dlevel * zp
            if pes_lsb > 0.0:
                yt = math.floor(yt / pes_lsb + 0.5) * pes_lsb
            y_meas = yt * track_rad
            if k < n_exc_y:
                y_meas += exc_y[k]
        if use_tab:
            rp = ref_tab[j, 0]
            rv = ref_tab[j, 1]
            rpn = ref_tab[j + 1, 0]
            rvn = ref_tab[j + 1, 1]
            target = rp
        else:
            rp = rpn
            rv = rvn
            rpn, rvn = reference_state(t + Tm, dist, tseek)
        cs[S_MODE] = 1.0 if (not use_tab and t < tseek) else 0.0  # seek mode while the reference moves
        if not use_tab:
            # reference currents for a design with modelled delay: the input that the
            # delayed nominal plant needs, u_ref(i) = a_ref(t_i + Td + Tm / 2) / Kf
            cs[S_RU_NOW] = reference_acceleration(t - Tm + td + 0.5 * Tm, dist, tseek) / kf
            cs[S_RU_NEXT] = reference_acceleration(t + td + 0.5 * Tm, dist, tseek) / kf
        u, sat = _controller_update(cp, cs, i, y_meas, rp, rv, rpn, rvn, j, dist, gain, ref_tab)
        if sat and status == STATUS_OK:
            status = STATUS_SATURATED
        if not math.isfinite(u):
            status = STATUS_DIVERGED
            break
        au = abs(u)
        if au > pk_u:
            pk_u = au
        # estimation error of the current estimate (head position vs C xhat)
        est = 0.0
        for col in range(n_c):
            est += cp[HDR + n_c * n_c + n_c + col] * cs[S_HDR + n_c + col]
        ee = (ypos - est) * inv_tr
        s2_est += ee * ee
        z = abs(cs[S_ZHAT])
        if z > pk_z:
            pk_z = z
        # metrics on the true head position at this update
        e_pos = ypos - target
        ae = abs(e_pos)
        if ae > div_lim or not math.isfinite(ae):
            status = STATUS_DIVERGED
            break
        # settle: inside the window from settle_t to the end of the record, for at
        # least the hold time; leaving the window after settling undoes it
        was_settled = settled
        if ae <= settle_win:
            if in_since < 0.0:
                in_since = t
            if not settled and t - in_since >= hold:
                settled = True
                settle_t = in_since
        else:
            in_since = -1.0
            if settled:
                settled = False
                settle_t = math.inf
                pk_after = 0.0
                s2_after = 0.0
                n_after = 0
        if was_settled and settled:
            pes = (y_meas - target) / track_rad
            apes = abs(pes)
            if apes > pk_after:
                pk_after = apes
            s2_after += pes * pes
            n_after += 1
        # seek failure test (paper Sec. 3.2): after the seek mode, the head must be held
        # within +-off_win for off_hold, that hold beginning no later than the deadline
        if t >= tseek and fine_t == math.inf:
            if ae <= off_win:
                if fine_since < 0.0:
                    fine_since = t
                if t - fine_since >= off_hold:
                    fine_t = fine_since
            else:
                fine_since = -1.0
        if t >= off_t0 and t <= off_t1 and ae > off_pk:
            off_pk = ae
        u_plant = u
        if j < n_exc_u:
            u_plant += exc_u[j]
        if rec_row >= 0:
            rec[rec_row, j, 0] = t
            rec[rec_row, j, 1] = ypos / track_rad
            rec[rec_row, j, 2] = rp / track_rad
            rec[rec_row, j, 3] = y_meas / track_rad
            rec[rec_row, j, 4] = ee
            rec[rec_row, j, 5] = cs[S_ZHAT]
            rec[rec_row, j, 6] = u
            rec[rec_row, j, 7] = cs[S_V]
            rec[rec_row, j, 8] = fr
            rec[rec_row, j, 9] = u_plant
        # input delay: u(j) reaches the plant Td = d Tm + tau later
        hist[hp] = u_plant
        il = hp - d
        if il < 0:
            il += H
        ie = il - 1
        if ie < 0:
            ie += H
        u_late = hist[il] if j - d >= 0 else 0.0
        u_early = hist[ie] if j - d - 1 >= 0 else 0.0
        hp += 1
        if hp == H:
            hp = 0
        dist_a = bias + torque_noise * dlevel * zt  # torque noise held over the frame
        if block2:
            fr = advance_period_modal(x, slip, u_early, u_late, gain, dist_a, coef, nsteps, slip_k, slip_cap,
                                      fscale, viscous)
        else:
            fr = advance_period(x, slip, u_early, u_late, gain, dist_a, Ad, Bd, nsteps, slip_k, slip_cap,
                                fscale, viscous, work, False)
        i += 1
        if i == r:
            i = 0
            k += 1
    write_metrics(out, b, status, settled, settle_t, fine_t, off_t0, n_after, pk_after, s2_after, s2_est, n_upd, pk_u,
                  e_pos, tseek, pk_z, off_pk, track_rad)


@numba.njit(cache=True, parallel=True, nogil=True)
def run_batch_kernel(cp, plant, loop, batch, inputs, seed, outputs):  # pragma: no cover - compiled
    """Run every seek of ``batch`` in parallel (:class:`Plant`, :class:`Loop`,
    :class:`Batch`, :class:`Inputs`, :class:`Outputs`); ``cp`` is the packed controller.

    ``inputs.reference``, when not empty, replaces the minimum-jerk reference by a
    tabulated desired state (rad, rad/s) at every update, and the metrics' target
    becomes the reference itself (tracking). ``excitation_u`` (A, per update) is added
    to the DAC output before the plant; ``excitation_y`` (rad, per frame) to the
    measurement (excitation for loop identification)."""
    for b in numba.prange(batch.distance_rad.shape[0]):
        _one_seek(b, cp, plant, loop, batch, inputs, seed, outputs)


_ENGINES: dict[tuple[str, bool], Any] = {}
#: Batches of at least this many seeks run a C controller's engine in parallel (when
#: numba has more than one thread).
PARALLEL_BATCH = 512


def engine(controller: Any = None, parallel: bool = False) -> Any:
    """The batch kernel with another controller update in place of the Python kernel's ``step``.

    ``controller`` is a :class:`vsme.codegen.loader.LoadedController` (its numba
    ``update`` and the ``scratch`` slots it needs); None: :func:`run_batch_kernel`
    itself. The same ``_one_seek`` loop is compiled again (not cached on disk: the
    update calls a library loaded in this process) with the update as its global, with
    the seeks in parallel (``prange``) when ``parallel``, else one after the other
    (which compiles in about half the time: small batches use it).
    """
    if controller is None:
        return run_batch_kernel
    got = _ENGINES.get((controller.key, parallel))
    if got is None:
        g = dict(globals())
        g["_controller_update"] = controller.update
        g["_CONTROLLER_SCRATCH"] = int(controller.scratch)
        g["_one_seek"] = numba.njit(nogil=True)(types.FunctionType(_one_seek.py_func.__code__, g, "_one_seek"))
        got = numba.njit(parallel=parallel, nogil=True)(
            types.FunctionType(run_batch_kernel.py_func.__code__, g, "run_batch_kernel"))
        _ENGINES[(controller.key, parallel)] = got
    return got


def run_batch(system: SeekSystem, distance_rad: NDArray[np.float64], seek_time_s: NDArray[np.float64],
              n_updates: NDArray[np.int64], spec: SeekSpec, seed: int, reference: NDArray[np.float64],
              excitation_u: NDArray[np.float64], excitation_y: NDArray[np.float64], metrics: NDArray[np.float64],
              trajectories: NDArray[np.float64], rec_index: NDArray[np.int64], controller: Any = None) -> None:
    """Pack a validated batch (:func:`vsme.simulate.seeks.simulate_seeks`) and run the kernel
    (with a compiled C ``controller``, :func:`engine`, if given)."""
    cp, plant, loop = pack(system)
    batch = make_batch(system, distance_rad, seek_time_s, n_updates, spec)
    par = controller is not None and batch.distance_rad.shape[0] >= PARALLEL_BATCH and numba.get_num_threads() > 1
    engine(controller, par)(cp, plant, loop, batch, Inputs(reference, excitation_u, excitation_y), np.uint64(seed),
                            Outputs(metrics, trajectories, rec_index))
