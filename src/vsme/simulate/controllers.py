"""Which controller runs in the loop: the Python kernel or the generated C.

``python`` is :func:`vsme.runtime.kernel.step`; ``c-double``, ``c-float`` and
``c-fixed`` are the C that ``vsme codegen`` writes for the same system
(:mod:`vsme.codegen`), compiled on first use (cached on disk) and called from the
engine's loop (:func:`vsme.simulate.kernel.engine`). :func:`controller_spec` reads a
system's numbers for the generator; :func:`range_extremes` runs the fixed-point range
analysis (simulated seeks replayed through the Python kernel).

A process-wide default (:func:`use_controller`) lets ``vsme reproduce`` run every
experiment on a C controller; cases the C cannot run (a measurement excitation, an
ADC without a whole number of codes per track) then run on the Python controller and
are listed by :func:`fallbacks`.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from typing import TYPE_CHECKING, Any

import numpy as np

from .._errors import ParameterError
from .._validate import shorten
from ..codegen import Generated, generate
from ..codegen.spec import CONTROLLERS, ControllerSpec

if TYPE_CHECKING:
    from ..codegen.ranges import Extremes
    from .system import SeekSystem

__all__ = ["CONTROLLERS", "check_controller", "select", "controller_spec", "range_extremes", "generated", "compiled",
           "use_controller", "default_controller", "fallbacks"]

_GENERATED: dict[tuple[str, str, str], Generated] = {}
_DEFAULT: list[Any] = ["python", False, []]  # kind, fall back when the C cannot run, the cases that did


def check_controller(kind: Any, name: str = "--controller") -> str:
    """``kind`` if it is one of :data:`vsme.codegen.spec.CONTROLLERS`."""
    if kind not in CONTROLLERS:
        raise ParameterError(name, f"must be one of {', '.join(CONTROLLERS)}, got {shorten(str(kind))}")
    return str(kind)


@contextlib.contextmanager
def use_controller(kind: str, *, fallback: bool = False) -> Iterator[list[str]]:
    """Run every simulation inside the block on ``kind`` unless it names another; with
    ``fallback``, a case the C cannot run runs on the Python controller and its reason
    is appended to the yielded list."""
    old = list(_DEFAULT)
    _DEFAULT[:] = [check_controller(kind), bool(fallback), []]
    try:
        yield _DEFAULT[2]
    finally:
        _DEFAULT[:] = old


def default_controller() -> tuple[str, bool]:
    """The controller of simulations that name none, and whether it may fall back."""
    return str(_DEFAULT[0]), bool(_DEFAULT[1])


def fallbacks() -> list[str]:
    """Reasons of the cases that fell back to the Python controller in the current block."""
    return list(_DEFAULT[2])


def note_fallback(reason: str) -> None:
    if reason not in _DEFAULT[2]:
        _DEFAULT[2].append(reason)


def controller_spec(system: SeekSystem, config_fingerprint: str = "") -> ControllerSpec:
    """The numbers of ``system``'s controller for the C generators."""
    dm, st, mdl = system.drive, system.settings, system.design.model
    return ControllerSpec.build(system.params, Tm=mdl.Tm, track_rad=dm.track_rad, adc_bits=dm.adc_bits,
                                pes_range_tracks=dm.pes_range_tracks, dac_bits=dm.dac_bits,
                                dac_full_scale_a=dm.dac_full_scale_a, vcm_gain=dm.vcm_gain, model_delay_s=mdl.delay_s,
                                current_margin=st.current_margin, min_time_s=st.min_time_s,
                                stroke_tracks=dm.stroke_tracks, estimator=system.estimator, law=system.vsm.law,
                                config_fingerprint=config_fingerprint, rigid_body=dm.rigid_body_coefficients,
                                calibration_error=st.calibration_error if st.reference_gain == "calibrated" else None)


def range_extremes(system: SeekSystem, simulate: Any, seed: int = 0) -> Extremes:
    """The range analysis' extremes: the seeks of :data:`~vsme.codegen.ranges.RANGE_SEEKS`
    (and the stroke), both directions, each VCM gain factor, at the special
    temperature's friction, simulated with the Python controller and replayed.

    ``simulate`` is :func:`vsme.simulate.seeks.recorded_seek` (passed in: the engine
    imports this module)."""
    from ..codegen.ranges import RANGE_SEEKS, replay_extremes

    dm = system.drive
    dist = [d for d in RANGE_SEEKS["distances_tracks"] if d < dm.stroke_tracks] + [float(np.floor(dm.stroke_tracks))]
    d_all, g_all = [], []
    for g in RANGE_SEEKS["gain_factors"]:
        for d in dist:
            d_all += [d, -d]
            g_all += [g, g]
    fscale = dm.special_scale / max(dm.friction_scale, 1e-300)
    seeks = []
    for k, (d, g) in enumerate(zip(d_all, g_all, strict=True)):
        res = simulate(system, d, g, fscale, k, seed)
        tr = res.trajectories[0]
        r = system.design.model.r
        y = tr["pes_tracks"][::r] * dm.track_rad
        seeks.append((y, d * dm.track_rad, float(res.metrics["seek_time_s"][0])))
    s = controller_spec(system)
    return replay_extremes(system.params, s.n, s.r, s.Tm, s.model_delay_s, s.vcm_gain, s.has_lag, seeks)


def generated(system: SeekSystem, precision: str, prefix: str = "vsme_ctrl", config_fingerprint: str = "",
              seed: int = 0, simulate: Any = None) -> Generated:
    """The generated C of ``system`` (cached in this process); fixed point needs
    ``simulate`` for its range analysis (:func:`range_extremes`)."""
    spec = controller_spec(system, config_fingerprint)
    key = (spec.fingerprint(), precision, prefix)
    got = _GENERATED.get(key)
    if got is None:
        if precision == "fixed" and simulate is None:
            raise ParameterError("simulate", "the fixed-point range analysis needs the engine (simulate_seeks)")
        ext = range_extremes(system, simulate, seed) if precision == "fixed" else None
        got = generate(spec, precision, prefix, ext)
        _GENERATED[key] = got
    return got


def compiled(system: SeekSystem, kind: str, simulate: Any) -> Any:
    """The loaded C controller ``kind`` (``c-double``, ``c-float``, ``c-fixed``) of ``system``
    (:class:`vsme.codegen.loader.LoadedController`); ``simulate`` as for :func:`generated`."""
    from ..codegen.loader import load

    precision = check_controller(kind).removeprefix("c-")
    prefix = f"vsme_{precision}"
    gen = generated(system, precision, prefix, simulate=simulate)
    return load(gen.spec, gen.header, gen.source, prefix)


def select(system: SeekSystem, distance_tracks: Any, controller: str | None, seeking: bool, excited: bool,
           simulate: Any) -> Any:
    """The loaded C controller a batch runs on (None: the Python kernel).

    Parameters
    ----------
    system : SeekSystem
    distance_tracks : ndarray, shape (B,)
        The batch's seek distances (tracks): the C seeks whole tracks.
    controller : str or None
        The batch's ``controller``; None: the process-wide default (:func:`use_controller`).
    seeking : bool
        The batch seeks (no tabulated reference).
    excited : bool
        The batch has a measurement excitation (which the ADC codes cannot carry).
    simulate : callable
        :func:`vsme.simulate.seeks.recorded_seek` (the fixed-point range analysis).

    Raises
    ------
    ParameterError
        Named ``controller`` when the C cannot run the batch, unless the default allows
        a fall-back (then the Python kernel runs and the reason is noted).
    """
    kind, fallback = (controller, False) if controller is not None else default_controller()
    kind = check_controller(kind, "controller")
    if kind == "python":
        return None
    reason = ""
    if excited:
        reason = "a measurement excitation (excitation_y) cannot pass through the ADC codes the C controllers read"
    elif seeking and np.any(np.asarray(distance_tracks) != np.round(distance_tracks)):
        reason = "the C controllers seek whole tracks (distance_tracks must be whole numbers)"
    if not reason:
        try:
            return compiled(system, kind, simulate)
        except ParameterError as exc:
            if not fallback:
                raise
            reason = f"{exc.name}: {exc.reason}"
    if not fallback:
        raise ParameterError("controller", f"{kind}: {reason}")
    note_fallback(reason)
    return None
