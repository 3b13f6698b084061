"""The simulated closed loop: one builder, the batched engine and seek populations.

:mod:`.system` (:class:`SeekSystem`, the single builder from a configuration to
design, drive, discontinuous term and settings), :mod:`.settings` (``[seek]``),
:mod:`.plan` (the drive's sub-step ZOH plan), :mod:`.seeks` (:func:`simulate_seeks`,
the public API of the engine), :mod:`.kernel` and :mod:`.lanes` (the scalar and the
lane engine, numba, loaded on the first simulation) over what both share:
:mod:`.spec` (:class:`SeekSpec`, the batch), :mod:`.packing` (the packed system and
the metrics row) and :mod:`.status` (:class:`SeekStatus`); :mod:`.rng` (counter-based
random numbers), :mod:`.population` (``[population]``) and :mod:`.bench` (``vsme bench``).

API: :class:`SeekSystem`, :func:`simulate_seeks`, :class:`SeekSpec`,
:class:`SeekResults`, :class:`SeekStatus`, :class:`SimSettings`, :class:`Population`.
"""

from .population import Population
from .seeks import SeekResults, simulate_seeks
from .settings import SimSettings
from .spec import SeekSpec
from .status import SeekStatus
from .system import SeekSystem

__all__ = ["Population", "SeekResults", "SeekSpec", "SeekStatus", "simulate_seeks", "SimSettings", "SeekSystem"]
