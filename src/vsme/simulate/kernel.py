"""The scalar seek engine (numba): many independent seeks of the closed loop, one per core at a time.

Each seek runs :func:`~vsme.simulate.loop.seek_loop`, the one seek loop, on 1-D state
arrays (one lane, plain floats; the lane engine, :mod:`vsme.simulate.lanes`, runs the
same loop on blocks of lanes): the drive (exact ZOH sub-steps, delay, friction), the PES
measurement (noise, ADC) and the controller's :func:`vsme.runtime.kernel.step`, keeping
only streaming metrics (O(1) memory per seek) plus, optionally, a trajectory. Seeks run
in parallel (``prange``); each draws its random numbers from counters keyed by
``(seed, seek_id)``, so results do not depend on batch composition. This engine also
runs drives that are not in modal form and, compiled with it (:func:`engine`), the
generated C controllers.

The kernel's inputs and its metrics row (:mod:`vsme.simulate.packing`) and the status
codes (:mod:`vsme.simulate.status`) are shared with the lane engine and live below both.
"""

from __future__ import annotations

import types
from typing import TYPE_CHECKING, Any

import numba
import numpy as np
from numpy.typing import NDArray

from .. import _jit as _numba_setup  # noqa: F401  (the cache directory, before any njit(cache=True))
from ..runtime.params import P_NNOTCH, S_HDR
from . import loop as _loop
from .loop import NF, seek_loop
from .packing import CHANNELS as CHANNELS
from .packing import METRICS as METRICS
from .packing import Batch as Batch
from .packing import Inputs, Outputs, make_batch, pack
from .packing import Loop as Loop
from .packing import Plant as Plant
from .packing import write_metrics as write_metrics
from .status import STATUS_DIVERGED as STATUS_DIVERGED
from .status import STATUS_OK as STATUS_OK
from .status import STATUS_SATURATED as STATUS_SATURATED

if TYPE_CHECKING:
    from .spec import SeekSpec
    from .system import SeekSystem

# Batch, Loop, Plant, CHANNELS, METRICS and write_metrics (the engines' shared layout) and the
# status codes are defined in .packing and .status (documented there), and importable from
# here as before
__all__ = ["run_batch", "run_batch_kernel", "engine"]


#: The float64 slots the controller update needs after the Python controller's state;
#: :func:`engine` compiles the loop with a C controller's.
_CONTROLLER_SCRATCH = 0


@numba.njit(cache=True, nogil=True)
def _one_lane(cp, plant, loop, batch, inputs, seed, outputs, order):  # pragma: no cover - compiled
    """The seeks ``order`` one after the other in one lane: :func:`~vsme.simulate.loop.seek_loop`
    on 1-D state arrays (plain floats)."""
    n_p = plant.C.shape[0]
    X = np.zeros(n_p)
    SL = np.zeros(plant.slip_k.shape[0])
    CS = np.zeros(S_HDR + 2 * loop.n_c + 2 * int(cp[P_NNOTCH]) + _CONTROLLER_SCRATCH)
    HI = np.zeros(plant.delay_periods + 2)  # ring buffer of DAC outputs, slot (update) % (d + 2)
    F = np.zeros(NF)
    W = np.zeros(3)
    work = np.empty(n_p)
    seek_loop(cp, plant, loop, batch, inputs, seed, outputs, order, X, SL, CS, HI, F, W, work)


@numba.njit(cache=True, parallel=True, nogil=True)
def run_batch_kernel(cp, plant, loop, batch, inputs, seed, outputs):  # pragma: no cover - compiled
    """Run every seek of ``batch`` in parallel (:class:`Plant`, :class:`Loop`,
    :class:`Batch`, :class:`Inputs`, :class:`Outputs`); ``cp`` is the packed controller.

    ``inputs.reference``, when not empty, replaces the minimum-jerk reference by a
    tabulated desired state (rad, rad/s) at every update, and the metrics' target
    becomes the reference itself (tracking). ``excitation_u`` (A, per update) is added
    to the DAC output before the plant; ``excitation_y`` (rad, per frame) to the
    measurement (excitation for loop identification)."""
    order = np.arange(batch.distance_rad.shape[0])
    for b in numba.prange(batch.distance_rad.shape[0]):
        _one_lane(cp, plant, loop, batch, inputs, seed, outputs, order[b : b + 1])


_ENGINES: dict[tuple[str, bool], Any] = {}
#: Batches of at least this many seeks run a C controller's engine in parallel (when
#: numba has more than one thread).
PARALLEL_BATCH = 512


def engine(controller: Any = None, parallel: bool = False) -> Any:
    """The batch kernel with another controller update in place of the Python kernel's ``step``.

    ``controller`` is a :class:`vsme.codegen.loader.LoadedController` (its numba
    ``update`` and the ``scratch`` slots it needs); None: :func:`run_batch_kernel`
    itself. The same seek loop (:func:`~vsme.simulate.loop.seek_loop`, one lane) is
    compiled again (not cached on disk: the
    update calls a library loaded in this process) with the update as its global, with
    the seeks in parallel (``prange``) when ``parallel``, else one after the other
    (which compiles in about half the time: small batches use it).
    """
    if controller is None:
        return run_batch_kernel
    got = _ENGINES.get((controller.key, parallel))
    if got is None:
        gl = dict(vars(_loop))
        gl["_controller_update"] = controller.update
        g = dict(globals())
        g["seek_loop"] = numba.njit(nogil=True)(types.FunctionType(seek_loop.py_func.__code__, gl, "seek_loop"))
        g["_CONTROLLER_SCRATCH"] = int(controller.scratch)
        g["_one_lane"] = numba.njit(nogil=True)(types.FunctionType(_one_lane.py_func.__code__, g, "_one_lane"))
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
