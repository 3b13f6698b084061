"""Shared set-up of the reproduction experiments: configuration, design, drive, sizes, progress.

One :class:`Context` is built per ``vsme reproduce`` run and handed to every
experiment, so they all use the same design, the same simulated drive and the same
seed, and the quick/full sizes are decided in one place.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

from ..config.loader import Config, default_config
from ..design.core import Design
from ..plant.drive import DriveModel
from ..simulate.settings import SimSettings
from ..simulate.system import SeekSystem

__all__ = ["Sizes", "Context", "Progress", "make_context", "failure_criterion", "settings_dict",
           "ID_SINUSOID", "ID_SEEK8", "ID_OPENLOOP", "ID_SYMPTOM", "ID_ABLATION", "ID_OFFSET"]

#: First seek ids of the small experiments (noise streams; disjoint from the
#: random-seek sets of ``[reproduce]``, which start at 1e6).
ID_SINUSOID = 0
ID_SEEK8 = 1000
ID_OPENLOOP = 2000
ID_SYMPTOM = 3000
ID_ABLATION = 10000
ID_OFFSET = 20000


@dataclass(frozen=True)
class Sizes:
    """Record lengths and seek counts of one run (full or ``--quick``): the ``[reproduce]``
    keys of the same names (``quick_*`` with ``--quick``).

    Attributes
    ----------
    sin_record_s : float
        Record of each sinusoidal run (s).
    sin_runs : int
        Noise realisations averaged per sinusoid case.
    ol_record_s : float
        Loop-identification record (s).
    random_seeks, calibration_seeks, tuning_seeks : int
        Seeks per controller in the evaluation set; seeks of the calibration and
        tuning sets.
    readings_seeks, every_seek_seeks, ablation_seeks, sensitivity_seeks : int
        Seeks per temperature of the integral-reading choice and of its evaluation,
        per variant of the ablation, per controller of the sensitivity map.
    sensitivity_damping_seeks : int
        Seeks per controller of each slice of the map at another damping of the
        lowest mode.
    robustness_seeks, release_curve_seeks, robust_tuning_seeks : int
        Seeks per cell of the design population: per controller in the robustness
        matrix, per release delay in its sensitivity curve, per candidate of the
        population rule (:mod:`vsme.experiments.robustness`).
    follow_records : int
        Track-following records per controller, temperature and gain factor
        (:mod:`vsme.experiments.track_following`).
    """

    sin_record_s: float
    sin_runs: int
    ol_record_s: float
    random_seeks: int
    calibration_seeks: int
    tuning_seeks: int
    readings_seeks: int
    every_seek_seeks: int
    ablation_seeks: int
    sensitivity_seeks: int
    sensitivity_damping_seeks: int
    robustness_seeks: int
    release_curve_seeks: int
    robust_tuning_seeks: int
    follow_records: int

    @classmethod
    def from_config(cls, cfg: Config, quick: bool) -> Sizes:
        """The sizes of ``[reproduce]`` (the ``quick_`` keys with ``quick``)."""
        r = cfg.reproduce
        pre = "quick_" if quick else ""
        return cls(**{f: r[pre + f] for f in cls.__dataclass_fields__})


class Progress:
    """The reproduction's progress in simulation batches (:class:`vsme._progress.Progress`:
    a bar on a terminal, a plain line every few seconds elsewhere; silent when
    ``enabled`` is False).

    Parameters
    ----------
    enabled : bool
        Say anything at all (the CLI passes ``not --quiet``).
    total : int
        Expected number of steps (may grow with :meth:`add`).
    """

    def __init__(self, enabled: bool, total: int = 0) -> None:
        from .._progress import Progress as _Progress

        self._p = _Progress("reproduce", total=total or None, unit="batch", quiet=not enabled)

    def stage(self, name: str) -> None:
        """Name the part now running."""
        self._p.stage(name)

    def add(self, n: int) -> None:
        """Announce ``n`` more steps than planned."""
        self._p.add(n)

    def step(self, n: int = 1) -> None:
        """Count ``n`` finished steps."""
        self._p.update(n)

    def note(self, text: str) -> None:
        """One line (the one-time kernel compilation)."""
        self._p.note(text)

    def close(self) -> None:
        """The last line; stop ticking."""
        self._p.close()


@dataclass(eq=False)
class Context:
    """Everything the experiments share.

    Attributes
    ----------
    cfg : Config
        Validated configuration (``[reproduce]`` included).
    system : SeekSystem
        The VSME with the ``[vsm]`` settings on the simulated drive at normal
        temperature (friction scale 1); the experiments multiply its friction per seek
        (``SeekSpec.friction_scale``) and derive the other controllers from it
        (:meth:`controller`).
    sizes : Sizes
    quick : bool
    seed : int
    progress : Progress
    """

    cfg: Config
    system: SeekSystem
    sizes: Sizes
    quick: bool
    seed: int
    progress: Progress = field(default_factory=lambda: Progress(False))

    @property
    def design(self) -> Design:
        """The paper's design (Sec. 3.1)."""
        return self.system.design

    @property
    def drive(self) -> DriveModel:
        """The simulated drive at normal temperature."""
        return self.system.drive

    @property
    def settings(self) -> SimSettings:
        """``[seek]``: reference rule, settle window, off-track test."""
        return self.system.settings

    @property
    def track_rad(self) -> float:
        """One track (rad)."""
        return self.system.track_rad

    @property
    def special_scale(self) -> float:
        """Friction scale of the special temperature (``[drive] special_scale``)."""
        return float(self.cfg.drive.special_scale)

    def controller(self, estimator: str, law: str = "none", **vsm: Any) -> SeekSystem:
        """The system with ``estimator`` and the ``[vsm]`` settings, another ``law`` and
        the given :class:`~vsme.runtime.params.VsmSettings` fields."""
        return self.system.replace(estimator=estimator, vsm=self.system.vsm.replace(law=law, **vsm))


def make_context(cfg: Config | None = None, *, quick: bool = False, progress: Progress | None = None) -> Context:
    """Build the shared context of a reproduction run.

    Parameters
    ----------
    cfg : Config, optional
        Default: the preset.
    quick : bool
        Use the ``quick_*`` sizes of ``[reproduce]``.
    progress : Progress, optional
    """
    cfg = default_config() if cfg is None else cfg
    return Context(cfg=cfg, system=SeekSystem.from_config(cfg, temperature="normal"),
                   sizes=Sizes.from_config(cfg, quick), quick=quick, seed=int(cfg.reproduce.seed),
                   progress=progress or Progress(False))


def settings_dict(settings: SimSettings) -> dict[str, float]:
    """Every field of a :class:`~vsme.simulate.settings.SimSettings` as a plain dict."""
    return {f.name: getattr(settings, f.name) for f in dataclasses.fields(settings)}


def failure_criterion(settings: SimSettings) -> dict[str, Any]:
    """The engine's seek-failure (off-track) test, described from its settings.

    After the end of the reference ``T`` the head must have been held within
    +-window for ``hold`` seconds, the hold beginning no later than ``T + timeout``.

    Returns
    -------
    dict
        ``kind`` (``"hold_by_deadline"``), ``window_tracks``, ``start_s`` (the
        timeout), ``hold_s`` and ``text`` (one sentence for the report);
        ``peak_interval_s``: the interval after ``T`` over which the engine's
        ``off_track_peak_tracks`` is taken.
    """
    w = float(settings.off_track_window_tracks)
    hold = float(settings.off_track_hold_s)
    a = float(settings.off_track_timeout_s)
    text = (f"after the end of the reference T, the head has not been held within +-{w:g} track "
            f"({w * 100:g} % of a pitch) for {hold * 1e3:g} ms, that hold beginning by T + {a * 1e3:g} ms")
    return {"kind": "hold_by_deadline", "window_tracks": w, "start_s": a, "hold_s": hold, "text": text,
            "peak_interval_s": [a, a + hold]}
