"""Floating-point operations of one control update, counted by construction.

The kernels of the engine are lane-generic (:mod:`vsme._simd`), so their ``py_func`` runs
as plain Python on one seek. :func:`count_ops` runs a kernel's Python source on
:class:`Counted` numbers, which count every addition, subtraction, multiplication,
division and square root they take part in (``flops``; divisions and square roots also
as ``divisions``, the slow ones), and every comparison, ``abs``, negation and floor
(``other``, not flops). The controller :func:`~vsme.runtime.kernel.step`, the plant period
:func:`~vsme.plant.kernels.advance_period_modal` and the reference
:func:`~vsme.runtime.kernel.reference_state` are counted that way on the system's own
packed parameters and plant; the engine's own arithmetic around them (the head position,
the PES, the noise, the metrics) is counted from its source line by line
(:func:`engine_ops`). :func:`step_ops` combines them into the operations per control
update of a workload, the numerator of the benchmark's roofline.
"""

from __future__ import annotations

import math
import types
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..plant.kernels import advance_period_modal
from ..runtime.kernel import reference_acceleration, reference_state, step
from ..runtime.params import S_MODE, S_SETTLE_FRAMES
from .system import SeekSystem

__all__ = ["Counted", "count_ops", "OpCount", "controller_ops", "plant_ops", "reference_ops", "engine_ops", "rng_ops",
           "step_ops"]


def _divide(a: float, b: float) -> float:
    """IEEE division (Python raises on a zero divisor; the kernels' selects may divide by one)."""
    if b != 0.0:
        return a / b
    if a == 0.0 or math.isnan(a):
        return math.nan
    return math.copysign(math.inf, a) * math.copysign(1.0, b)


class Counted:
    """A float that counts the operations it takes part in (into a shared :class:`Counter`)."""

    __slots__ = ("v", "c")

    def __init__(self, v: float, c: Counter[str]) -> None:
        self.v = float(v)
        self.c = c

    def _op(self, other: Any, fn: Callable[[float, float], float], kind: str, swap: bool = False) -> Counted:
        o = other.v if isinstance(other, Counted) else float(other)
        self.c["flops"] += 1
        if kind == "div":
            self.c["divisions"] += 1
        return Counted(fn(o, self.v) if swap else fn(self.v, o), self.c)

    def __add__(self, o: Any) -> Counted:
        return self._op(o, lambda a, b: a + b, "add")

    def __radd__(self, o: Any) -> Counted:
        return self._op(o, lambda a, b: a + b, "add", True)

    def __sub__(self, o: Any) -> Counted:
        return self._op(o, lambda a, b: a - b, "add")

    def __rsub__(self, o: Any) -> Counted:
        return self._op(o, lambda a, b: a - b, "add", True)

    def __mul__(self, o: Any) -> Counted:
        return self._op(o, lambda a, b: a * b, "mul")

    def __rmul__(self, o: Any) -> Counted:
        return self._op(o, lambda a, b: a * b, "mul", True)

    def __truediv__(self, o: Any) -> Counted:
        return self._op(o, _divide, "div")

    def __rtruediv__(self, o: Any) -> Counted:
        return self._op(o, _divide, "div", True)

    def _other(self, v: Any) -> Any:
        self.c["other"] += 1
        return v

    def __neg__(self) -> Counted:
        return self._other(Counted(-self.v, self.c))

    def __abs__(self) -> Counted:
        return self._other(Counted(abs(self.v), self.c))

    def __floor__(self) -> Counted:
        return self._other(Counted(float(math.floor(self.v)), self.c))

    def _cmp(self, o: Any, fn: Callable[[float, float], bool]) -> bool:
        return bool(self._other(fn(self.v, o.v if isinstance(o, Counted) else float(o))))

    def __lt__(self, o: Any) -> bool:
        return self._cmp(o, lambda a, b: a < b)

    def __le__(self, o: Any) -> bool:
        return self._cmp(o, lambda a, b: a <= b)

    def __gt__(self, o: Any) -> bool:
        return self._cmp(o, lambda a, b: a > b)

    def __ge__(self, o: Any) -> bool:
        return self._cmp(o, lambda a, b: a >= b)

    def __eq__(self, o: Any) -> bool:
        return self._cmp(o, lambda a, b: a == b)

    def __ne__(self, o: Any) -> bool:
        return self._cmp(o, lambda a, b: a != b)

    __hash__ = None  # type: ignore[assignment]

    def floor(self) -> Counted:
        """``np.floor`` of a Counted (NumPy calls this method on an object)."""
        return self.__floor__()

    def sqrt(self) -> Counted:
        """The square root (a flop, and a slow one: counted with the divisions)."""
        self.c["flops"] += 1
        self.c["divisions"] += 1
        return Counted(math.sqrt(self.v), self.c)

    def __float__(self) -> float:
        return self.v

    def __int__(self) -> int:
        return int(self.v)


def _counted(a: Any, c: Counter[str]) -> Any:
    """``a`` (a number or an array) with every element :class:`Counted`."""
    if np.ndim(a) == 0:
        return Counted(float(a), c)
    return np.array([Counted(float(v), c) for v in np.ravel(a)], dtype=object).reshape(np.shape(a))


@dataclass(frozen=True)
class OpCount:
    """Operations of a piece of arithmetic.

    Attributes
    ----------
    flops : float
        Additions, subtractions, multiplications, divisions and square roots.
    divisions : float
        Of which divisions and square roots (the long-latency, low-throughput ones).
    other : float
        Comparisons, ``abs``, negations, floors (selects and moves are not counted).
    """

    flops: float = 0.0
    divisions: float = 0.0
    other: float = 0.0

    def __add__(self, o: OpCount) -> OpCount:
        return OpCount(self.flops + o.flops, self.divisions + o.divisions, self.other + o.other)

    def scaled(self, w: float) -> OpCount:
        """Every count times ``w``."""
        return OpCount(self.flops * w, self.divisions * w, self.other * w)

    def as_dict(self) -> dict[str, float]:
        """The counts as a JSON-ready dict."""
        return {"flops": self.flops, "divisions": self.divisions, "other": self.other}


def _python(fn: Any) -> Callable[..., Any]:
    """The plain-Python source of a numba kernel, with the kernels it calls (by a global
    name) also their plain-Python source, so that :class:`Counted` numbers run through."""
    from numba.core.registry import CPUDispatcher

    f = fn.py_func if isinstance(fn, CPUDispatcher) else fn
    g = dict(f.__globals__)
    for name in f.__code__.co_names:
        if isinstance(g.get(name), CPUDispatcher):
            g[name] = _python(g[name])
    return types.FunctionType(f.__code__, g, f.__name__, f.__defaults__, f.__closure__)


def count_ops(fn: Callable[..., Any], *args: Any) -> OpCount:
    """Run the plain-Python ``fn`` on ``args`` and count its operations.

    An argument given as ``("count", value)`` (a number or an array) is passed as
    :class:`Counted` numbers (an object array for an array); the others as they are.
    """
    c: Counter[str] = Counter()
    real = [(_counted(a[1], c) if isinstance(a, tuple) and len(a) == 2 and a[0] == "count" else a) for a in args]
    fn(*real)
    return OpCount(float(c["flops"]), float(c["divisions"]), float(c["other"]))


def controller_ops(system: SeekSystem, seeking: bool = False) -> OpCount:
    """Operations of :func:`~vsme.runtime.kernel.step` per control update, averaged over
    a frame of ``r`` updates (the measurement update at ``i = 0``), on the system's
    packed controller; ``seeking`` sets the seek mode (it changes only selects)."""
    cp = system.params
    n, r = system.design.model.n, system.design.model.r
    from ..runtime.params import new_state

    cs0 = new_state(n, n_notch=len(system.design.notches))
    cs0[S_MODE] = 1.0 if seeking else 0.0
    cs0[S_SETTLE_FRAMES] = 5.0  # away from the initial-value compensation's frame
    total = OpCount()
    for i in range(r):
        total = total + count_ops(step.py_func, ("count", cp), ("count", cs0), i, ("count", 1e-6),
                                  ("count", 1e-4), ("count", 0.1), ("count", 1e-4), ("count", 0.1))
    return total.scaled(1.0 / r)


def plant_ops(system: SeekSystem) -> OpCount:
    """Operations of one control period of the plant
    (:func:`~vsme.plant.kernels.advance_period_modal`): every sub-step of both segments
    with the drive's friction elements."""
    plan, dm = system.plan, system.drive
    if not plan.block2:
        raise ValueError("the operation count covers the modal plant kernel")
    k, cap, fs, visc = dm.friction_arrays()
    x = np.full(plan.C.size, 1e-6)
    slip = np.zeros(k.size)
    return count_ops(advance_period_modal.py_func, ("count", x), ("count", slip), ("count", 0.01), ("count", 0.01),
                     ("count", 1.0), ("count", 1e-4), plan.modal_coef, plan.nsteps, k, cap, ("count", fs), visc)


def reference_ops(moving: bool) -> tuple[OpCount, OpCount]:
    """Operations of :func:`~vsme.runtime.kernel.reference_state` and of
    :func:`~vsme.runtime.kernel.reference_acceleration` while the reference moves
    (``moving``) or at rest."""
    t = 0.5e-3 if moving else 2e-3
    args = (("count", t), ("count", 1e-4), ("count", 1e-3))
    return count_ops(reference_state.py_func, *args), count_ops(reference_acceleration.py_func, *args)


def engine_ops(system: SeekSystem) -> tuple[OpCount, OpCount]:
    """The loop's own arithmetic around the kernels (:func:`~vsme.simulate.loop.seek_loop`,
    read line by line): ``(per update, per frame)``.

    Per update: the head position ``C x`` (``2 n_p``), the time ``j Tm``, ``t + Tm`` and
    ``j + 1`` (3), the estimation error ``C xhat`` and its square sum (``2 n_c + 4``), the
    position error (1), the settle and seek-failure bookkeeping (``t - since`` twice and
    the PES's square sum and count while settled: 5, counted at every update, an upper
    bound); with modelled delay the reference currents' arguments and scaling (7, two
    divisions by ``Kf``; without it they are not used, and the loop does not compute
    them). Per frame: the PES ``y / track``, noise, ADC rounding and back to rad (up to
    8, one division), the PES against the target (2, one division), the torque input
    ``bias + noise level z`` (3), and the noise itself: a Box-Muller pair per frame,
    counted from the generator's own source (:func:`rng_ops`).
    """
    n_p = system.plan.C.size
    n_c = system.design.model.n
    dm = system.drive
    update = OpCount(flops=2 * n_p + 3 + 2 * n_c + 4 + 1 + 5, divisions=0, other=6)
    if _lag(system):
        update = update + OpCount(flops=7 + 2, divisions=2)
    frame = OpCount(flops=2 + (3 if dm.pes_noise_tracks > 0 else 0) + (3 if dm.pes_lsb_tracks > 0 else 0) + 2 + 3,
                    divisions=1 + (1 if dm.pes_lsb_tracks > 0 else 0), other=1)
    return update, frame + rng_ops()


def rng_ops() -> OpCount:
    """Operations of one normal pair (:mod:`vsme.simulate.rng`), counted by running the
    floating-point part of the generator's source (``log``, ``sqrt``, ``sincos``, the
    products) on :class:`Counted` numbers; the exponent's conversion to a float (2), and
    the two uniforms (``(v - 1) + 2**-53``: 2 each) are added from the source. Bit moves
    and the integer hash are not floating-point operations and are not counted."""
    from .rng_kernels import _box_muller

    c: Counter[str] = Counter()
    _python(_box_muller)(Counted(1.2, c), Counted(-3.0, c), Counted(0.3, c))
    return OpCount(float(c["flops"]) + 2.0 + 4.0, float(c["divisions"]), float(c["other"]))


def _lag(system: SeekSystem) -> bool:
    """The design models the delay: the controller reads the reference currents."""
    mdl = system.design.model
    return mdl.n - mdl.n_plant > 0 and mdl.n > 2


def step_ops(system: SeekSystem, distance_tracks: float, duration_s: float) -> dict[str, Any]:
    """Operations per control update of ``distance_tracks`` seeks simulated for
    ``duration_s`` (the benchmark workload), by section and in total.

    The reference is weighted by the share of updates at which it moves (``0 < t + Tm
    < T``), the controller by the share in seek mode, the measurement update and the
    noise by ``1 / r``.

    Returns
    -------
    dict
        ``sections``: ``{name: OpCount.as_dict()}`` per update; ``total``: the sum;
        ``updates``: updates per seek; ``moving_share``: the share of updates with a
        moving reference.
    """
    mdl = system.design.model
    r, Tm = mdl.r, mdl.Tm
    n_upd = int(math.ceil(duration_s / mdl.Ts - 1e-9)) * r
    T = float(system.seek_duration(distance_tracks))
    t = np.arange(n_upd) * Tm
    moving = float(np.mean((t + Tm > 0.0) & (t + Tm < T)))
    ref_m, acc_m = reference_ops(True)
    ref_r, acc_r = reference_ops(False)
    per_update, per_frame = engine_ops(system)
    seek_share = float(np.mean(t < T))
    reference = ref_m.scaled(moving) + ref_r.scaled(1.0 - moving)
    if _lag(system):
        reference = reference + (acc_m.scaled(moving) + acc_r.scaled(1.0 - moving)).scaled(2.0)
    sections = {
        "controller": controller_ops(system, True).scaled(seek_share) + controller_ops(system, False).scaled(
            1.0 - seek_share),
        "plant": plant_ops(system),
        "reference": reference,
        "engine": per_update + per_frame.scaled(1.0 / r),
    }
    total = OpCount()
    for v in sections.values():
        total = total + v
    return {"sections": {k: v.as_dict() for k, v in sections.items()}, "total": total.as_dict(), "updates": n_upd,
            "moving_share": moving}
