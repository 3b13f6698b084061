"""The unit of campaign work: simulate one chunk of seek ids, return its columns.

:func:`compute_chunk` is what the local backends and Dask workers run. It is a
pure function of its :class:`ChunkTask` (configuration, seed, id range), so a
chunk's rows do not depend on who computes it. Each process caches the design,
drive and population of the last configurations it saw (designing is cheap but
not free, and a tuning run asks for the same few configurations many times); where the
tasks are made, :func:`prepare` validates a configuration and leaves its build in
that cache, so a local backend's workers do not design it again.
"""

from __future__ import annotations

import contextlib
import json
import threading
from collections import OrderedDict
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._errors import ParameterError, SimulationError
from .._version import __version__
from ..config.loader import Config, parse_config
from ..simulate.packing import METRICS
from ..simulate.population import PARAM_COLUMNS, Population
from ..simulate.seeks import simulate_seeks
from ..simulate.status import STATUS_DTYPE
from ..simulate.system import SeekSystem

__all__ = ["ChunkTask", "CampaignSystem", "compute_chunk", "config_data", "config_json", "prepare", "column_types",
           "COLUMNS", "kernels_concurrent", "THREAD_SAFE_LAYERS"]


def config_data(cfg: Config) -> dict[str, dict[str, Any]]:
    """Every set value of a validated config (``None`` = absent optional key dropped),
    such that ``parse_config(config_data(cfg))`` gives the same values anywhere."""
    return {s: {k: v for k, v in sec.items() if v is not None} for s, sec in cfg.as_dict().items()}


def config_json(data: dict[str, dict[str, Any]]) -> str:
    """The canonical JSON of :func:`config_data` that a :class:`ChunkTask` carries."""
    return json.dumps(data, sort_keys=True, separators=(",", ":"))


def column_types() -> dict[str, str]:
    """Column name -> NumPy dtype name of a campaign table, in table order (``status``:
    :class:`~vsme.simulate.status.SeekStatus` codes, int8)."""
    types = {"seek_id": "uint64"}
    types.update({c: "float64" for c in PARAM_COLUMNS})
    for m in METRICS:
        types[m] = {"off_track": "bool", "status": STATUS_DTYPE.name}.get(m, "float64")
    return types


COLUMNS: tuple[str, ...] = tuple(column_types())


@dataclass(frozen=True)
class ChunkTask:
    """One chunk of one campaign.

    Attributes
    ----------
    config_json : str
        Canonical JSON of :func:`config_data` (the full configuration).
    seed : int
    start, stop : int
        Seek ids ``start .. stop - 1``.
    version : str
        vsme version of the submitting process (workers refuse a mismatch).
    threads : int
        numba threads this task may use (1: one core per worker).
    tag : Any
        Opaque label returned unchanged (e.g. a tuning candidate index).
    controller : str
        The controller in the loop (:data:`vsme.codegen.spec.CONTROLLERS`).
    """

    config_json: str
    seed: int
    start: int
    stop: int
    version: str
    threads: int = 1
    tag: Any = None
    controller: str = "python"


@dataclass(frozen=True)
class CampaignSystem:
    """A configuration's population and the system its seeks run on (built once per process).

    Attributes
    ----------
    population : Population
        ``[population]``.
    system : SeekSystem
        The population's estimator and law on the drive at normal temperature: the
        population sets each seek's temperature through its friction scale.
    """

    population: Population
    system: SeekSystem

    @classmethod
    def build(cls, cfg: Config) -> CampaignSystem:
        """Validate and build (raises :class:`~vsme.ConfigError` naming the key).

        The population's longest seek on its weakest drive is checked by the rule
        ``vsme seek`` applies to ``--distance``
        (:meth:`~vsme.simulate.system.SeekSystem.check_seek`)."""
        pop = Population.from_config(cfg)
        system = SeekSystem.from_config(cfg, estimator=pop.estimator, law=pop.law, temperature="normal")
        system.check_seek(pop.distance_max, "population.distance_max_tracks",
                          gain_factor=pop.gain_factor[0] * system.drive.gain_factor)
        return cls(pop, system)

    def check_controller(self, controller: str) -> None:
        """Refuse a C controller the population's seeks cannot run on (fractional distances)."""
        if controller != "python" and not self.population.whole_tracks:
            raise ParameterError(
                "--controller", f"{controller} seeks whole tracks: set [population] whole_tracks = true"
            )

    def simulate(self, seed: int, start: int, stop: int, controller: str = "python") -> dict[str, np.ndarray]:
        """Columns of seeks ``start .. stop - 1`` (see :func:`column_types`) with ``controller`` in the loop."""
        params = self.population.draw(seed, start, stop)
        res = simulate_seeks(self.population.spec(params), self.system, seed=seed, controller=controller)
        cols: dict[str, np.ndarray] = {}
        for name, dt in column_types().items():
            src = params[name] if name in params else res.metrics[name]
            cols[name] = np.ascontiguousarray(src, dtype=dt)
        return cols


_CACHE: OrderedDict[str, CampaignSystem] = OrderedDict()
_CACHE_SIZE = 64
_CACHE_LOCK = threading.Lock()
#: One kernel call at a time in this process, unless numba's threading layer lets
#: threads launch kernels at once (:func:`kernels_concurrent`).
_LOCK = threading.Lock()
_CONCURRENT: list[bool] = []
#: numba's threading layers that let several threads launch parallel kernels at once
#: (the ``workqueue`` layer does not).
THREAD_SAFE_LAYERS = ("omp", "tbb")


def kernels_concurrent() -> bool:
    """True when threads of this process may run the engine's kernels at the same time:
    numba's threading layer, started here if it was not, is one of
    :data:`THREAD_SAFE_LAYERS`. Otherwise (or if the layer cannot be asked) every kernel
    call holds one lock."""
    with _CACHE_LOCK:
        if not _CONCURRENT:
            import numba

            try:
                from numba.np.ufunc.parallel import _launch_threads

                _launch_threads()
                layer = str(numba.threading_layer())
            except Exception:  # noqa: BLE001 - a layer that cannot be asked is not known to be thread-safe
                layer = ""
            _CONCURRENT.append(layer in THREAD_SAFE_LAYERS)
        return _CONCURRENT[0]


def _context(config_json: str) -> CampaignSystem:
    with _CACHE_LOCK:
        ctx = _CACHE.get(config_json)
        if ctx is None:
            # every value of a configuration validated where the task was made (run_campaign and
            # tune build it first): none counts as given, so a key at its preset value is not taken
            # for one that contradicts the plant form (given-ness only decides such refusals)
            ctx = CampaignSystem.build(parse_config(json.loads(config_json), source="<campaign>", given={}))
        _remember(config_json, ctx)
        return ctx


def _remember(text: str, ctx: CampaignSystem) -> None:
    """Keep ``ctx`` as the most recent entry of the cache (the caller holds ``_CACHE_LOCK``)."""
    _CACHE[text] = ctx
    _CACHE.move_to_end(text)
    while len(_CACHE) > _CACHE_SIZE:
        _CACHE.popitem(last=False)


def prepare(cfg: Config) -> tuple[str, CampaignSystem]:
    """Validate ``cfg`` for campaign tasks where they are made: the tasks' ``config_json``
    and the system built (raises :class:`~vsme.ConfigError` naming the key).

    The system is remembered by this process, so a local backend's workers (its threads)
    run the tasks on it instead of building it again. It is the one they would build: a
    configuration parsed back from its JSON with no key marked given holds the same values,
    and which keys are given decides only refusals, made here.
    """
    text = config_json(config_data(cfg))
    ctx = CampaignSystem.build(cfg)
    with _CACHE_LOCK:
        _remember(text, ctx)
    return text, ctx


def compute_chunk(task: ChunkTask) -> tuple[ChunkTask, dict[str, np.ndarray]]:
    """Simulate one chunk; returns the task (for bookkeeping) and its columns.

    Threads of one process may call it at once (:class:`~vsme.campaign.backend.LocalThreads`,
    a Dask worker's threads): the kernels then run side by side when
    :func:`kernels_concurrent`, one after the other otherwise; numba's thread count is
    set for the calling thread only."""
    import numba

    if task.version != __version__:
        raise SimulationError(f"worker runs vsme {__version__}, the campaign was submitted by vsme {task.version}: "
                              "install the same version on every worker")
    ctx = _context(task.config_json)
    with contextlib.nullcontext() if kernels_concurrent() else _LOCK:
        old = numba.get_num_threads()
        numba.set_num_threads(max(1, min(task.threads, int(numba.config.NUMBA_NUM_THREADS))))  # type: ignore[attr-defined]
        try:
            cols = ctx.simulate(task.seed, task.start, task.stop, task.controller)
        finally:
            numba.set_num_threads(old)
    return task, cols
