"""The lane engine: blocks of seeks advanced together in SIMD registers.

The scalar engine (:mod:`vsme.simulate.kernel`) runs one seek per core at a time. Here a
core advances a block of :data:`~vsme._simd.LANES` seeks together, through the same seek
loop (:func:`~vsme.simulate.loop.seek_loop`): every per-seek value (plant and friction
states, controller state, reference, noise, the streaming metrics) is a row of a
structure-of-arrays block ``(rows, LANES)``, and the very kernels the scalar engine
calls — the controller :func:`~vsme.runtime.kernel.step`, the plant period
:func:`~vsme.plant.kernels.advance_period_modal`, the reference
:func:`~vsme.runtime.kernel.reference_state` — run on whole rows, each operation one
packed instruction across the lanes (they are lane-generic, :mod:`vsme._simd`). The
loop's per-seek branches (PES and DAC quantisation, saturation, divergence, the settle
and off-track bookkeeping) are selects.

Lanes stay in step: a lane whose seek ends (or diverges, then masked until the frame
ends) is handed to the next seek of its block's queue at the next frame start; a lane
with nothing left idles, masked. The random numbers (Box-Muller with vsme's own ``log``
and ``sincos``, :mod:`vsme.simulate.rng`) are drawn for all lanes of a block at once, in
SIMD registers, bit for bit as one lane draws them. Threads run blocks in parallel
(``prange``), each block its share of the batch, longest seeks first.

Every lane performs the scalar engine's operations in the same order (no fast-math,
no contraction), so every metric and every recorded trajectory of every seek is bit for
bit the scalar engine's, whatever the batch, its order and the lane a seek lands in;
``tests/test_lanes.py`` proves it. The lanes record trajectories and take a tabulated
reference and the excitations as one lane does; they run drives in modal form
(:func:`supports`) and the Python controller (a compiled C controller runs on the scalar
engine).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numba
import numpy as np
from numpy.typing import NDArray

from .. import _jit as _numba_setup  # noqa: F401  (the cache directory, before any njit(cache=True))
from .._simd import LANES
from ..runtime.params import P_NNOTCH, S_HDR
from .loop import NF, seek_loop
from .packing import Inputs, Outputs, make_batch, pack

if TYPE_CHECKING:
    from .spec import SeekSpec
    from .system import SeekSystem

__all__ = ["run_lanes", "run_lanes_kernel", "lane_groups", "supports", "LANES"]

@numba.njit(cache=True, nogil=True)
def _run_block(cp, plant, loop, batch, inputs, seed, outputs, order):  # pragma: no cover - compiled
    """The seeks ``order`` (batch indices) through one block of LANES lanes:
    :func:`~vsme.simulate.loop.seek_loop` on 2-D state blocks ``(rows, LANES)``."""
    n_p = plant.C.shape[0]
    X = np.zeros((n_p, LANES))
    SL = np.zeros((plant.slip_k.shape[0], LANES))
    CS = np.zeros((S_HDR + 2 * loop.n_c + 2 * int(cp[P_NNOTCH]), LANES))
    HI = np.zeros((plant.delay_periods + 2, LANES))  # ring buffer of DAC outputs, slot (block update) % (d + 2)
    F = np.zeros((NF, LANES))
    W = np.zeros((3, LANES))  # scratch of the noise draw
    work = np.empty(n_p)  # (the dense plant's scratch: not used on a block)
    seek_loop(cp, plant, loop, batch, inputs, seed, outputs, order, X, SL, CS, HI, F, W, work)


@numba.njit(cache=True, parallel=True, nogil=True)
def run_lanes_kernel(cp, plant, loop, batch, inputs, seed, outputs, order, bounds):  # pragma: no cover - compiled
    """Run lane blocks in parallel: block ``g`` runs the seeks ``order[bounds[g]:bounds[g + 1]]``
    (:class:`~vsme.simulate.packing.Plant`, ``Loop``, ``Batch``, ``Inputs``, ``Outputs``)."""
    for g in numba.prange(bounds.shape[0] - 1):
        _run_block(cp, plant, loop, batch, inputs, seed, outputs, order[bounds[g] : bounds[g + 1]])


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
              n_updates: NDArray[np.int64], spec: SeekSpec, seed: int, reference: NDArray[np.float64],
              excitation_u: NDArray[np.float64], excitation_y: NDArray[np.float64], metrics: NDArray[np.float64],
              trajectories: NDArray[np.float64], rec_index: NDArray[np.int64]) -> None:
    """Pack a validated batch (:func:`vsme.simulate.seeks.simulate_seeks`) and run the lane
    kernel: one lane block per numba thread (the arguments of
    :func:`vsme.simulate.kernel.run_batch`)."""
    cp, plant, loop = pack(system)
    batch = make_batch(system, distance_rad, seek_time_s, n_updates, spec)
    order, bounds = lane_groups(batch.n_updates, numba.get_num_threads())
    run_lanes_kernel(cp, plant, loop, batch, Inputs(reference, excitation_u, excitation_y), np.uint64(seed),
                     Outputs(metrics, trajectories, rec_index), order, bounds)
