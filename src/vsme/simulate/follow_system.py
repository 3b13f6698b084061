"""One way from a configuration to a track-following run: :class:`FollowSystem`.

:meth:`FollowSystem.from_config` builds the drive, its secondary actuator, the cases,
the disturbances, the controller (vsme's design of ``[estimator]`` / ``[regulator]``
through :class:`~vsme.simulate.system.SeekSystem`, or the user's ``[controller]``
stages) and the ``[follow]`` settings, each from its own section. Per case it gives
the linear loop lifted to the PES rate (:func:`vsme.design.follow_loop.follow_loop`),
its analytic budget and the margins of each stage and of the whole.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from .._errors import ConfigError, ParameterError
from ..config.loader import Config, default_config
from ..design.analysis import lifted_controller
from ..design.budget import SourceCost, analytic_budget
from ..design.external import Lifted, UserController, dual_stage, lifted_model
from ..design.follow_loop import FollowLoop, FollowPlant, follow_loop, follow_plant
from ..discretise.zoh import zoh
from ..plant.disturbance import Disturbances
from ..plant.drive import DriveModel
from ..plant.secondary import Case, SecondaryActuator, cases_from_config
from .system import SeekSystem

if TYPE_CHECKING:
    from ..design.margins import LoopMargins

__all__ = ["FollowSettings", "FollowSystem", "engine_reason", "resolve_engine", "STAGES"]

#: The loops whose margins are reported: the whole loop, the secondary stage alone
#: (the VCM's inputs cut) and the VCM stage with the secondary loop closed,
#: ``(L - L_s) / (1 + L_s)``, so that ``1 + L = (1 + L_s)(1 + L_v)`` (the decoupled design's
#: product of sensitivities).
STAGES = ("all", "secondary", "vcm")


@dataclass(frozen=True)
class FollowSettings:
    """The ``[follow]`` section: record length, dropped transient, plant steps, records, engine."""

    duration_s: float = 0.2
    settle_s: float = 0.02
    substeps: int = 10
    records: int = 8
    diverge_tracks: float = 10.0
    engine: str = "auto"

    @classmethod
    def from_config(cls, cfg: Config) -> FollowSettings:
        """The settings of a configuration (``settle_s`` below ``duration_s``)."""
        f = cfg.follow
        if f.settle_s >= f.duration_s:
            raise ConfigError("follow.settle_s", f"must be less than duration_s ({f.duration_s:g} s), got "
                                                 f"{f.settle_s:g}")
        return cls(f.duration_s, f.settle_s, f.substeps, f.records, f.diverge_tracks, f.engine)


@dataclass(frozen=True, eq=False)
class FollowSystem:
    """Everything a track-following run needs (module docstring).

    Attributes
    ----------
    drive : DriveModel
        The drive before the cases' factors.
    secondary : SecondaryActuator or None
    cases : tuple of Case
    disturbances : Disturbances
    controller : UserController
        The user's stages (the VCM stage only with ``kind = "user"``).
    seek : SeekSystem or None
        vsme's design of the VCM stage (``kind = "vsme"``), with its estimator and law.
    settings : FollowSettings
    """

    drive: DriveModel
    secondary: SecondaryActuator | None
    cases: tuple[Case, ...]
    disturbances: Disturbances
    controller: UserController
    seek: SeekSystem | None
    settings: FollowSettings
    Ts: float
    r: int

    @classmethod
    def from_config(cls, cfg: Config | None = None, *, estimator: str = "vsme", law: str | None = None,
                    temperature: str | float | None = None) -> FollowSystem:
        """Build the system of a configuration (errors name the key)."""
        cfg = default_config() if cfg is None else cfg
        secondary = SecondaryActuator.from_config(cfg)
        controller = UserController.from_config(cfg, secondary_stage=secondary is not None)
        settings = FollowSettings.from_config(cfg)
        seek = None
        if cfg.controller.kind == "vsme":
            seek = SeekSystem.from_config(cfg, estimator=estimator, law=law, temperature=temperature,
                                          track_following=True)
            drive = seek.drive
        else:
            drive = DriveModel.from_config(cfg)
            if temperature is not None:
                drive = drive.replace(temperature=temperature)
        if cfg.disturbance.generator == "benchmark" and settings.records != 1:
            raise ConfigError("follow.records", "the benchmark generator has one set of sequences: records must "
                                                "be 1 (use generator = \"vsme\" for independent records)")
        cases = tuple(cases_from_config(cfg))
        for c in cases:
            try:
                c.drive(drive)
            except ParameterError as exc:
                raise ConfigError(exc.name, exc.reason) from None
        Ts = 1.0 / cfg.drive.sampling_hz
        dist = Disturbances.from_config(cfg, drive)
        fs = cls(drive, secondary, cases, dist, controller, seek, settings, Ts, int(cfg.drive.multirate))
        fs.engine  # noqa: B018  (an engine = "seek" the loop cannot run is an error naming the key)
        return fs

    def replace(self, **changes: object) -> FollowSystem:
        """A copy with some fields changed."""
        return dataclasses.replace(self, **changes)  # type: ignore[arg-type]

    # ----------------------------------------------------------------- derived
    @property
    def kind(self) -> str:
        """``vsme`` or ``user``: who designed the VCM stage."""
        return "vsme" if self.seek is not None else "user"

    @property
    def engine(self) -> str:
        """``seek`` or ``linear``: what runs the records (``[follow] engine``,
        :func:`resolve_engine`)."""
        return resolve_engine(self)

    @property
    def per_frame(self) -> int:
        """Plant steps per PES frame (``r x substeps``)."""
        return self.r * self.settings.substeps

    @property
    def dt(self) -> float:
        """Plant step (s)."""
        return self.Ts / self.per_frame

    @property
    def track_rad(self) -> float:
        """Track pitch (rad)."""
        return self.drive.track_rad

    def case_drive(self, case: Case) -> DriveModel:
        """The drive under a case."""
        return case.drive(self.drive)

    def case_secondary(self, case: Case) -> SecondaryActuator | None:
        """The secondary actuator under a case."""
        return None if self.secondary is None else self.secondary.with_case(case)

    def plant(self, case: Case) -> FollowPlant:
        """Both stages of a case at the plant step."""
        return follow_plant(self.case_drive(case), self.case_secondary(case), self.Ts, self.r,
                            self.settings.substeps)

    def vcm_controller(self) -> Lifted:
        """The VCM stage lifted to the frame rate (input the measurement, rad)."""
        if self.seek is None:
            return self.controller.lifted_vcm(self.r, self.drive)
        d = self.seek.design
        est = d.estimator if self.seek.estimator == "vsme" else d.conventional
        return lifted_controller(d.model, est, d.regulator, d.notches)

    def lifted_controller(self) -> Lifted:
        """Both stages joined (:func:`vsme.design.external.dual_stage`): input the
        measurement (rad), output ``[u_v(0..r-1); u_s(0..r-1)]``. The decoupled
        structure models the nominal secondary actuator at the update rate."""
        vcm = self.vcm_controller()
        if self.secondary is None:
            return vcm
        sec = self.controller.lifted_secondary(self.r, self.drive)
        model = None
        if self.controller.structure == "decoupled":
            A, B, C = self.secondary.linear_model(self.drive.arm_length_m)
            Phi, Gam = zoh(A, B, self.Ts / self.r)
            model = lifted_model(Phi, Gam, C, self.r)
        return dual_stage(vcm, sec, self.controller.structure, model)

    def loop(self, case: Case) -> FollowLoop:
        """The linear closed loop of a case, lifted to the PES rate."""
        return follow_loop(self.plant(case), self.lifted_controller())

    def analytic_budget(self, case: Case) -> dict[str, SourceCost]:
        """Each source's stationary cost on a case's linear loop (and ``total``)."""
        return analytic_budget(self.loop(case), self.disturbances)

    def margins(self, case: Case) -> dict[str, LoopMargins]:
        """Margins of :data:`STAGES` (single stage: ``all`` only) at the PES rate."""
        from ..design.stages import stage_margins

        sec = None if self.secondary is None else self.controller.lifted_secondary(self.r, self.drive)
        return stage_margins(self.plant(case), self.lifted_controller(), sec)

    def three_sigma_pct(self, var_rad2: float) -> float:
        """3-sigma (% of the track pitch) of a variance in rad^2."""
        return 300.0 * math.sqrt(max(var_rad2, 0.0)) / self.track_rad


def engine_reason(fs: FollowSystem) -> str:
    """Why the seek engine (:mod:`vsme.simulate.follow_engine`) cannot run the records of
    ``fs`` (empty when it can)."""
    if fs.secondary is not None:
        return "the seek engine drives the VCM alone (the drive has a [secondary] actuator)"
    if fs.seek is None:
        return "the seek engine runs vsme's design ([controller] kind = \"user\")"
    if fs.disturbances.generator == "benchmark":
        return "the seek engine runs whole PES frames ([disturbance] generator = \"benchmark\" does not)"
    return ""


def resolve_engine(fs: FollowSystem) -> str:
    """The engine ``[follow] engine`` names for ``fs`` (``auto`` resolved); an error
    naming the key when ``seek`` is asked for a loop it cannot run."""
    asked = fs.settings.engine
    why = engine_reason(fs)
    if asked == "seek" and why:
        raise ConfigError("follow.engine", f"cannot be seek: {why}; use linear or auto")
    if asked == "auto":
        return "linear" if why else "seek"
    return asked
