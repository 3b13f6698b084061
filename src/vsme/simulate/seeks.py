"""Batched seek simulation: the public Python API over the numba engine.

:func:`simulate_seeks` runs a :class:`~vsme.simulate.spec.SeekSpec` (importable from here
too) on the lane or the scalar engine and returns :class:`SeekResults`. This module sits
above both engines and loads them (and numba) on the first simulation only.

>>> import vsme
>>> from vsme.simulate.seeks import SeekSpec, simulate_seeks
>>> res = simulate_seeks(SeekSpec.uniform(8.0, n=4), vsme.SeekSystem.from_config())
>>> res.metrics["status"].tolist(), bool(res.metrics["off_track"].any())
([0, 0, 0, 0], False)
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._errors import ConfigError, ParameterError, SimulationError
from .._validate import as_int
from .spec import SeekSpec
from .status import check_status
from .system import MAX_RECORDED_UPDATES, MAX_UPDATES_PER_SEEK, SeekSystem

# SeekSpec is defined in .spec (below both engines) and importable from here as before;
# it is documented where it is defined
__all__ = [
    "SeekResults",
    "simulate_seeks",
    "recorded_seek",
    "ENGINES",
    "ENGINE_ENV",
    "LANE_SEEKS_PER_THREAD",
    "MAX_UPDATES_PER_SEEK",
    "MAX_RECORDED_UPDATES",
]

#: The engines :func:`simulate_seeks` runs: ``auto`` chooses ``lanes`` (blocks of seeks in
#: SIMD lanes, :mod:`vsme.simulate.lanes`) when the batch qualifies, else ``scalar`` (one
#: seek per core at a time, :mod:`vsme.simulate.kernel`, which also runs drives that are
#: not in modal form and the compiled C controllers). Both run the one seek loop
#: (:mod:`vsme.simulate.loop`), record trajectories, take a tabulated reference and the
#: excitations, and give the same metrics and trajectories, bit for bit.
ENGINES = ("auto", "lanes", "scalar")
#: ``auto`` runs the lane engine on batches of at least this many seeks per numba thread
#: (smaller batches finish sooner one seek per thread on the scalar engine).
LANE_SEEKS_PER_THREAD = 4
#: Environment variable that replaces ``engine="auto"`` (one of :data:`ENGINES`), e.g.
#: ``VSME_ENGINE=scalar vsme campaign ...`` to time a campaign on the scalar engine.
ENGINE_ENV = "VSME_ENGINE"

Array = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class SeekResults:
    """Per-seek metrics (dict of arrays, length B) and optional trajectories.

    ``metrics["status"]`` (int8): a :class:`~vsme.simulate.status.SeekStatus` code, 0 ok,
    1 DAC saturated at some update, 2 diverged (the seek was stopped; settle time ``inf``
    and counted off-track), 3 unsettled (not inside the settle window for the hold time
    at the end of the record; takes precedence over 1). ``settle_time_s`` is the start
    of the last stay inside the window that lasts to the end of the record (and at least
    the hold time), ``inf`` when there is none: a head that leaves the window after
    entering it is not settled. Errors in tracks, currents in A, times in s. ``engine``:
    the engine that ran (``lanes`` or ``scalar``).
    """

    metrics: dict[str, Array]
    trajectories: dict[int, dict[str, Array]] = field(default_factory=dict)
    spec: SeekSpec | None = None
    engine: str = "scalar"

    def table(self) -> dict[str, NDArray[Any]]:
        """Columns with ``seek_id`` first (for Parquet tables)."""
        ids = self.spec.seek_id if self.spec is not None else np.arange(len(self.metrics["status"]), dtype=np.uint64)
        out: dict[str, NDArray[Any]] = {"seek_id": ids}
        out.update(self.metrics)
        return out


def recorded_seek(system: SeekSystem, distance_tracks: float, gain_factor: float, friction_scale: float,
                  seek_id: int, seed: int = 0) -> SeekResults:
    """One seek on the Python controller, its trajectory recorded (the fixed-point range
    analysis, :func:`vsme.simulate.controllers.range_extremes`)."""
    spec = SeekSpec([distance_tracks], gain_factor, friction_scale, 1.0, np.array([seek_id], dtype=np.uint64))
    return simulate_seeks(spec, system, seed=seed, record=[0], controller="python")


def simulate_seeks(
    spec: SeekSpec,
    system: SeekSystem | None = None,
    *,
    seed: int = 0,
    record: Iterable[int] = (),
    reference: Any = None,
    excitation_u: Any = None,
    excitation_y: Any = None,
    controller: str | None = None,
    engine: str = "auto",
) -> SeekResults:
    """Simulate a batch of seeks on the closed loop.

    Parameters
    ----------
    spec : SeekSpec
        The seeks.
    system : SeekSystem, optional
        Design, drive, discontinuous term, settings and estimator
        (:meth:`SeekSystem.from_config`; default the preset's VSME). The drive's
        ``gain_factor`` and friction scale multiply the per-seek values of ``spec``.
    seed : int
        Seed of the counter-based noise (>= 0).
    record : sequence of int
        Positions in the batch whose trajectories are kept (every control update).
    reference : ndarray, shape (n_upd + 1, 2), optional
        Tabulated desired state (rad, rad/s) at every control update, replacing the
        minimum-jerk seek (e.g. the paper's sinusoidal tracking); needs
        ``spec.duration_s`` with ``n_upd`` updates. Metrics then measure tracking
        error against this reference.
    excitation_u : ndarray, shape (<= n_upd,), optional
        Current (A) added to the DAC output before the plant, per update.
    excitation_y : ndarray, shape (<= n_frames,), optional
        Position (rad) added to the measurement, per frame.
    controller : {"python", "c-double", "c-float", "c-fixed"}, optional
        The controller in the loop (:mod:`vsme.simulate.controllers`); default the
        process-wide one (:func:`~vsme.simulate.controllers.use_controller`, else
        ``python``). The C controllers read the servo field's track number and the ADC
        code, so they seek whole tracks and take no ``excitation_y``.
    engine : {"auto", "lanes", "scalar"}
        :data:`ENGINES`: ``auto`` runs the lane engine unless the batch is small
        (:data:`LANE_SEEKS_PER_THREAD`), the drive is not in modal form or a C
        controller is in the loop (the environment variable :data:`ENGINE_ENV` may
        replace ``auto``); ``lanes`` insists on it (a batch it cannot run is an error).

    Returns
    -------
    SeekResults
    """
    from .kernel import run_batch  # numba: loaded on the first simulation
    from .packing import CHANNELS, METRICS

    sysm = SeekSystem.from_config() if system is None else system
    if not isinstance(sysm, SeekSystem):
        raise ParameterError("system", f"expected a SeekSystem, got {type(sysm).__name__}")
    if engine not in ENGINES:
        raise ParameterError("engine", f"must be one of {', '.join(ENGINES)}; got {engine!r}")
    seed = as_int(seed, "seed", lo=0, hi=2**63 - 1)
    mdl = sysm.design.model
    st = sysm.settings
    Tm, r = mdl.Tm, mdl.r
    gains = spec.gain_factor * sysm.drive.gain_factor  # each seek's drive: its reference's gain ([seek] reference_gain)
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        tseek = np.asarray(sysm.seek_duration(spec.distance_tracks, gains), dtype=float)
    if reference is None and not np.all(np.isfinite(tseek)):
        b = int(np.argmax(~np.isfinite(tseek)))
        raise ParameterError("distance_tracks",
                             f"seek {b}: {sysm.unreachable(float(spec.distance_tracks[b]), float(gains[b]))}")
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        dur = tseek + st.post_seek_s if spec.duration_s is None else spec.duration_s
        frames = np.ceil(dur / mdl.Ts - 1e-9)
    # the number of updates is checked as a float, before any integer cast or allocation
    if not np.all(np.isfinite(frames)) or np.max(frames) * r > MAX_UPDATES_PER_SEEK:
        b = int(np.argmax(np.where(np.isfinite(frames), frames, np.inf)))
        raise ParameterError("distance_tracks" if spec.duration_s is None else "duration_s",
                             f"seek {b} needs {frames[b] * r:.3g} control updates ({dur[b]:.3g} s simulated); "
                             f"the engine takes at most {MAX_UPDATES_PER_SEEK:.0e} per seek")
    n_frames = frames.astype(np.int64)
    # the last update is at n_frames Ts - Tm: it must reach the end of the latest hold. A
    # duration that covers the hold but whose last update falls short of it by less than
    # a frame (frame rounding at any Ts) gets the frames it needs; one that does not
    # cover the hold at all is an error
    need = tseek + st.record_after_seek_s
    short = dur < need - 1e-12
    if reference is None:
        with np.errstate(over="ignore", invalid="ignore"):
            cover = np.ceil((need + Tm) / mdl.Ts - 1e-9)
        n_frames = np.where(~short & (n_frames * mdl.Ts - Tm < need - 1e-12),
                            np.maximum(n_frames, np.where(np.isfinite(cover), cover, 0).astype(np.int64)), n_frames)
    if reference is None and np.any(short):
        b = int(np.argmax(short))
        raise ParameterError(
            "duration_s",
            f"seek {b} is simulated for {dur[b]:g} s, shorter than its reference ({tseek[b]:g} s) plus the "
            f"seek-failure test ({st.record_after_seek_s:g} s)",
        )
    n_upd = n_frames * r
    B = spec.size
    rec_list = [as_int(int(i), "record", lo=0, hi=B - 1) for i in record]
    rec_index = np.full(B, -1, dtype=np.int64)
    for row, i in enumerate(rec_list):
        rec_index[i] = row
    n_max = int(n_upd[rec_list].max()) if rec_list else 1
    if rec_list and n_max * len(rec_list) > MAX_RECORDED_UPDATES:
        raise ParameterError("record", f"{len(rec_list)} recorded seek(s) of {n_max} control updates exceed the "
                                       f"{MAX_RECORDED_UPDATES} updates a batch may record")
    # NaN marks updates a seek never reached (a diverged seek ends early): trimmed below
    rec = np.full((max(1, len(rec_list)), n_max, len(CHANNELS)), np.nan)
    out = np.zeros((B, len(METRICS)))
    if reference is None:
        ref_tab = np.zeros((0, 2))
    else:
        ref_tab = np.ascontiguousarray(reference, dtype=float)
        if ref_tab.ndim != 2 or ref_tab.shape[1] != 2 or ref_tab.shape[0] < int(n_upd.max()) + 1:
            raise ParameterError("reference", f"expected shape (>= {int(n_upd.max()) + 1}, 2), got {ref_tab.shape}")
        if not np.all(np.isfinite(ref_tab)):
            raise ParameterError("reference", "must be finite")
    exc_u = np.zeros(0) if excitation_u is None else np.ascontiguousarray(excitation_u, dtype=float).ravel()
    exc_y = np.zeros(0) if excitation_y is None else np.ascontiguousarray(excitation_y, dtype=float).ravel()
    for nm, a in (("excitation_u", exc_u), ("excitation_y", exc_y)):
        if not np.all(np.isfinite(a)):
            raise ParameterError(nm, "must be finite")
    from .controllers import select

    loaded = select(sysm, spec.distance_tracks, controller, reference is None, exc_y.size > 0, recorded_seek)
    if loaded is not None:
        if engine == "lanes":
            raise ParameterError(
                "engine", "the lane engine runs the Python controller only; a C controller runs on the scalar engine"
            )
        used = "scalar"
    else:
        used = _engine(engine, sysm, B)
    if used == "lanes":
        from .lanes import run_lanes

        run_lanes(sysm, spec.distance_tracks * sysm.track_rad, tseek, n_upd, spec, seed, ref_tab, exc_u, exc_y,
                  out, rec, rec_index)
    else:
        run_batch(sysm, spec.distance_tracks * sysm.track_rad, tseek, n_upd, spec, seed, ref_tab, exc_u, exc_y,
                  out, rec, rec_index, controller=loaded)
    metrics: dict[str, NDArray[Any]] = {name: out[:, j].copy() for j, name in enumerate(METRICS)}
    try:  # the float row of codes the engine wrote, checked rather than cast
        metrics["status"] = check_status(metrics["status"], "status")
    except ConfigError as exc:
        raise SimulationError(f"the {used} engine wrote a status that is not a SeekStatus code ({exc})") from None
    metrics["off_track"] = metrics["off_track"].astype(bool)
    trajectories = {}
    for row, i in enumerate(rec_list):
        nu = int(n_upd[i])
        reached = np.isfinite(rec[row, :nu, 0])
        nu = int(np.argmin(reached)) if not reached.all() else nu  # the updates simulated, in order
        trajectories[i] = {name: rec[row, :nu, c].copy() for c, name in enumerate(CHANNELS)}
    return SeekResults(metrics=metrics, trajectories=trajectories, spec=spec, engine=used)


def _engine(engine: str, system: SeekSystem, seeks: int) -> str:
    """The engine that runs a batch (:data:`ENGINES`; ``auto`` as :data:`ENGINE_ENV` sets it)."""
    if engine == "auto":
        engine = os.environ.get(ENGINE_ENV, "auto").strip() or "auto"
        if engine not in ENGINES:
            raise ParameterError(ENGINE_ENV, f"must be one of {', '.join(ENGINES)}; got {engine!r}")
    if engine == "auto":
        import numba

        if seeks < LANE_SEEKS_PER_THREAD * numba.get_num_threads():
            return "scalar"
    if engine == "scalar":
        return "scalar"
    from .lanes import supports

    if supports(system):
        return "lanes"
    if engine == "lanes":
        raise ParameterError("engine", "the lane engine cannot run this batch: the drive is not in modal form; use "
                                       "engine='auto' or 'scalar'")
    return "scalar"
