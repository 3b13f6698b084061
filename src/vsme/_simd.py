"""Lane-generic arithmetic: one kernel source for one seek or for a block of seeks.

A kernel written with the helpers of this module (:func:`lane_get`, :func:`lane_put`,
:func:`where`, ...) runs on one seek when its state arrays are 1-D (``state[slot]``,
plain floats, the scalar engine) and on :data:`LANES` seeks at once when they are 2-D
(``state[slot, lane]``, shape ``(slots, LANES)``, C-contiguous): numba then types every
per-seek value as :class:`F64Lanes`, an LLVM vector of ``LANES`` doubles, and each
operation becomes one packed instruction (or a few, on a narrower CPU) across the
lanes. The vector operations are plain IEEE ``fadd``/``fsub``/``fmul``/``fdiv``
without fast-math flags, so each lane computes bit for bit what the scalar kernel
computes (no contraction into fused multiply-adds, no reassociation).

Per-seek branches are written as selects (:func:`where`): both sides are evaluated
and the condition picks one per lane. Branches on shared parameters stay ordinary
``if`` statements. Without numba (``py_func``) every helper is the plain-Python
scalar operation, so the kernels still run, and can be instrumented, in Python.

Arithmetic on :class:`F64Lanes` accepts another lane vector or a Python number on
either side (a number is broadcast); comparisons give a :class:`LaneMask`, combined
with ``&`` and ``|`` (and :func:`lane_not`, since ``~`` is not negation on a Python
bool).
"""

from __future__ import annotations

import math
import operator
from typing import Any

import numpy as np
from llvmlite import ir  # type: ignore[import-untyped]
from numba.core import cgutils, types
from numba.extending import intrinsic as _intrinsic
from numba.extending import models, overload, register_model

from . import _jit as _numba_setup  # noqa: F401  (the cache directory, before any njit(cache=True))

__all__ = ["LANES", "F64Lanes", "LaneMask", "lane_get", "lane_put", "lane_zero", "where", "lane_floor",
           "lane_floor_int", "lane_sqrt", "f64_from_bits", "bits_from_f64", "lane_finite", "lane_all", "lane_any",
           "lane_not", "vec_fma", "lane_count", "cell", "set_cell", "clear_lane"]

#: Seeks per lane block: two AVX-512 registers of doubles (four AVX2 registers), so that
#: two independent instruction streams hide the latency of each operation.
LANES = 16


class F64Lanes(types.Type):
    """numba type of ``count`` float64 lanes (an LLVM ``<count x double>``)."""

    def __init__(self, count: int) -> None:
        self.count = count
        super().__init__(name=f"F64Lanes({count})")


class LaneMask(types.Type):
    """numba type of ``count`` per-lane booleans (an LLVM ``<count x i1>``)."""

    def __init__(self, count: int) -> None:
        self.count = count
        super().__init__(name=f"LaneMask({count})")


#: numba's ``intrinsic`` decorator, untyped: its results are called with the typing
#: context left out
intrinsic: Any = _intrinsic

VEC = F64Lanes(LANES)
MASK = LaneMask(LANES)


@register_model(F64Lanes)
class _VecModel(models.PrimitiveModel):
    def __init__(self, dmm: Any, fe_type: F64Lanes) -> None:
        super().__init__(dmm, fe_type, ir.VectorType(ir.DoubleType(), fe_type.count))


@register_model(LaneMask)
class _MaskModel(models.PrimitiveModel):
    def __init__(self, dmm: Any, fe_type: LaneMask) -> None:
        super().__init__(dmm, fe_type, ir.VectorType(ir.IntType(1), fe_type.count))


def _is_vec(t: Any) -> bool:
    return isinstance(t, F64Lanes)


def _is_num(t: Any) -> bool:
    return isinstance(t, (types.Float, types.Integer))


# ----------------------------------------------------------------------------- intrinsics
def _splat_ir(builder: Any, value: Any, n: int) -> Any:
    vec = ir.VectorType(value.type, n)
    v = builder.insert_element(ir.Constant(vec, ir.Undefined), value, ir.Constant(ir.IntType(32), 0))
    return builder.shuffle_vector(
        v, ir.Constant(vec, ir.Undefined), ir.Constant(ir.VectorType(ir.IntType(32), n), [0] * n)
    )


@intrinsic
def _splat(typingctx: Any, x: Any) -> Any:
    def codegen(context: Any, builder: Any, sig: Any, args: Any) -> Any:
        val = context.cast(builder, args[0], sig.args[0], types.float64)
        return _splat_ir(builder, val, LANES)
    return VEC(x), codegen


def _binary(name: str, result: Any = VEC, operand: Any = VEC) -> Any:
    """An intrinsic of the LLVM instruction ``name`` on two lane values."""
    @intrinsic
    def _op(typingctx: Any, a: Any, b: Any) -> Any:
        def codegen(context: Any, builder: Any, sig: Any, args: Any) -> Any:
            return getattr(builder, name)(args[0], args[1])
        return result(operand, operand), codegen
    return _op


_vadd, _vsub, _vmul, _vdiv = (_binary(n) for n in ("fadd", "fsub", "fmul", "fdiv"))
_mand, _mor = _binary("and_", MASK, MASK), _binary("or_", MASK, MASK)


def _compare(op: str) -> Any:
    @intrinsic
    def _cmp(typingctx: Any, a: Any, b: Any) -> Any:
        def codegen(context: Any, builder: Any, sig: Any, args: Any) -> Any:
            return builder.fcmp_ordered(op, args[0], args[1]) if op != "!=" else \
                builder.fcmp_unordered(op, args[0], args[1])
        return MASK(VEC, VEC), codegen
    return _cmp


@intrinsic
def _mnot(typingctx: Any, m: Any) -> Any:
    def codegen(context: Any, builder: Any, sig: Any, args: Any) -> Any:
        ones = ir.Constant(ir.VectorType(ir.IntType(1), LANES), [1] * LANES)
        return builder.xor(args[0], ones)
    return MASK(MASK), codegen


def _reduce(all_: bool) -> Any:
    @intrinsic
    def _red(typingctx: Any, m: Any) -> Any:
        def codegen(context: Any, builder: Any, sig: Any, args: Any) -> Any:
            bits = builder.bitcast(args[0], ir.IntType(LANES))
            ref = ir.Constant(ir.IntType(LANES), (1 << LANES) - 1 if all_ else 0)
            return builder.icmp_unsigned("==" if all_ else "!=", bits, ref)
        return types.boolean(MASK), codegen
    return _red


_mall, _many = _reduce(True), _reduce(False)


@intrinsic
def _select(typingctx: Any, m: Any, a: Any, b: Any) -> Any:
    def codegen(context: Any, builder: Any, sig: Any, args: Any) -> Any:
        return builder.select(args[0], args[1], args[2])
    return VEC(MASK, VEC, VEC), codegen


def _unary_intrinsic(llvm_name: str) -> Any:
    @intrinsic
    def _op(typingctx: Any, a: Any) -> Any:
        def codegen(context: Any, builder: Any, sig: Any, args: Any) -> Any:
            vt = ir.VectorType(ir.DoubleType(), LANES)
            fn = cgutils.get_or_insert_function(builder.module, ir.FunctionType(vt, [vt]),
                                                f"llvm.{llvm_name}.v{LANES}f64")
            return builder.call(fn, [args[0]])
        return VEC(VEC), codegen
    return _op


_vfabs, _vfloor, _vsqrt = _unary_intrinsic("fabs"), _unary_intrinsic("floor"), _unary_intrinsic("sqrt")


@intrinsic
def _vneg(typingctx: Any, a: Any) -> Any:
    def codegen(context: Any, builder: Any, sig: Any, args: Any) -> Any:
        return builder.fneg(args[0])
    return VEC(VEC), codegen


@intrinsic
def vec_fma(typingctx: Any, a: Any, b: Any, c: Any) -> Any:
    """``a * b + c`` rounded once (``llvm.fma``): only for the peak-throughput probe of
    the benchmark; the kernels never contract."""
    def codegen(context: Any, builder: Any, sig: Any, args: Any) -> Any:
        vt = ir.VectorType(ir.DoubleType(), LANES)
        fn = cgutils.get_or_insert_function(builder.module, ir.FunctionType(vt, [vt, vt, vt]), f"llvm.fma.v{LANES}f64")
        return builder.call(fn, list(args))
    return VEC(VEC, VEC, VEC), codegen


def _row_pointer(context: Any, builder: Any, aty: Any, arr: Any, row: Any) -> Any:
    """Row ``row`` of a C-contiguous ``(rows, LANES)`` block: ``data + row LANES`` doubles,
    an offset the compiler knows (the array's runtime strides are not read, which keeps
    each row's address a constant from the block's base; :func:`_lane_block` refuses any
    other layout when the kernel compiles)."""
    ary = context.make_array(aty)(context, builder, arr)
    base = builder.bitcast(ary.data, ir.PointerType(ir.VectorType(ir.DoubleType(), LANES)))
    return builder.gep(base, [row], inbounds=True)


@intrinsic
def _vload(typingctx: Any, arr: Any, row: Any) -> Any:
    def codegen(context: Any, builder: Any, sig: Any, args: Any) -> Any:
        row = context.cast(builder, args[1], sig.args[1], types.intp)
        return builder.load(_row_pointer(context, builder, sig.args[0], args[0], row), align=8)
    return VEC(arr, row), codegen


@intrinsic
def _vstore(typingctx: Any, arr: Any, row: Any, v: Any) -> Any:
    def codegen(context: Any, builder: Any, sig: Any, args: Any) -> Any:
        row = context.cast(builder, args[1], sig.args[1], types.intp)
        builder.store(args[2], _row_pointer(context, builder, sig.args[0], args[0], row), align=8)
        return context.get_dummy_value()
    return types.none(arr, row, VEC), codegen


@intrinsic
def f64_from_bits(typingctx: Any, b: Any) -> Any:
    """The double whose IEEE bit pattern is the uint64 ``b`` (a scalar bit move; NumPy's
    ``view(np.float64)``)."""
    def codegen(context: Any, builder: Any, sig: Any, args: Any) -> Any:
        return builder.bitcast(args[0], ir.DoubleType())
    return types.float64(types.uint64), codegen


@intrinsic
def bits_from_f64(typingctx: Any, x: Any) -> Any:
    """The IEEE bit pattern of the double ``x`` as a uint64 (NumPy's ``view(np.uint64)``)."""
    def codegen(context: Any, builder: Any, sig: Any, args: Any) -> Any:
        return builder.bitcast(args[0], ir.IntType(64))
    return types.uint64(types.float64), codegen


# ----------------------------------------------------------------------------- operators
def _as_vec_impl(t: Any) -> Any:
    if _is_vec(t):
        return lambda x: x
    if _is_num(t):
        return lambda x: _splat(x)
    return None


def _as_vec(x: Any) -> Any:  # pragma: no cover - numba only
    raise NotImplementedError


@overload(_as_vec, strict=False)
def _as_vec_ol(x: Any) -> Any:
    return _as_vec_impl(x)


def _register_binary(op: Any, vop: Any) -> None:
    @overload(op, strict=False)
    def _ol(a: Any, b: Any) -> Any:
        if (_is_vec(a) and (_is_vec(b) or _is_num(b))) or (_is_num(a) and _is_vec(b)):
            return lambda a, b: vop(_as_vec(a), _as_vec(b))
        return None


for _op, _v in ((operator.add, _vadd), (operator.sub, _vsub), (operator.mul, _vmul), (operator.truediv, _vdiv),
                (operator.iadd, _vadd), (operator.isub, _vsub), (operator.imul, _vmul), (operator.itruediv, _vdiv)):
    _register_binary(_op, _v)
for _op, _sym in ((operator.lt, "<"), (operator.le, "<="), (operator.gt, ">"), (operator.ge, ">="),
                  (operator.eq, "=="), (operator.ne, "!=")):
    _register_binary(_op, _compare(_sym))


@overload(operator.neg, strict=False)
def _neg_ol(a: Any) -> Any:
    if _is_vec(a):
        return lambda a: _vneg(a)
    return None


@overload(abs, strict=False)
def _abs_ol(a: Any) -> Any:
    if _is_vec(a):
        return lambda a: _vfabs(a)
    return None


for _op, _m in ((operator.and_, _mand), (operator.or_, _mor), (operator.iand, _mand), (operator.ior, _mor)):
    def _reg(op: Any = _op, m: Any = _m) -> None:
        @overload(op, strict=False)
        def _ol(a: Any, b: Any) -> Any:
            if isinstance(a, LaneMask) and isinstance(b, LaneMask):
                return lambda a, b: m(a, b)
            return None
    _reg()


# ----------------------------------------------------------------------------- helpers
def lane_get(arr: Any, i: int) -> Any:
    """Slot ``i`` of a state array: ``arr[i]`` (1-D) or row ``i`` as lanes (2-D: a
    C-contiguous float64 ``(rows, LANES)`` block; compiled code reads exactly ``LANES``
    doubles of the row, so the caller allocates the block with that many columns)."""
    return arr[i]


def lane_put(arr: Any, i: int, v: Any) -> None:
    """Write slot ``i`` of a state array (a number is broadcast over the lanes)."""
    arr[i] = v


def lane_zero(like: Any) -> Any:
    """``0.0`` in the lane shape of ``like``: a float for a 1-D state array or a float,
    lanes for a 2-D state array or lanes."""
    return 0.0


def where(c: Any, a: Any, b: Any) -> Any:
    """``a if c else b``, per lane when ``c`` is a :class:`LaneMask` (both evaluated)."""
    return a if c else b


def lane_floor(x: Any) -> Any:
    """``floor(x)`` as a float."""
    return np.floor(x)


def lane_sqrt(x: Any) -> Any:
    """``math.sqrt(x)``, correctly rounded (IEEE), per lane (in Python, a number's own
    ``sqrt`` method if it has one: the operation counter's)."""
    own = getattr(x, "sqrt", None)
    return own() if own is not None else math.sqrt(x)


def lane_floor_int(x: Any) -> Any:
    """``math.floor(x)``: the floor through a 64-bit integer (numba's ``math.floor``),
    as lanes of floats for lanes."""
    return math.floor(x)


def lane_finite(x: Any) -> Any:
    """Neither infinite nor NaN."""
    return math.isfinite(x)


def lane_all(m: Any) -> bool:
    """Every lane of ``m`` is true (``m`` itself for a bool)."""
    return bool(m)


def lane_any(m: Any) -> bool:
    """Some lane of ``m`` is true (``m`` itself for a bool)."""
    return bool(m)


def lane_not(m: Any) -> Any:
    """Logical negation, per lane."""
    return not m


def _lane_block(arr: Any) -> bool:
    """A 2-D state array of a lane block (C-contiguous float64, ``LANES`` columns by
    construction of its caller); any other 2-D array is refused at compile time."""
    if not (isinstance(arr, types.Array) and arr.ndim == 2):
        return False
    if arr.layout != "C" or arr.dtype != types.float64:
        raise TypeError(f"a lane block is a C-contiguous float64 (rows, {LANES}) array, got {arr}")
    return True


@overload(lane_get, strict=False)
def _lane_get_ol(arr: Any, i: Any) -> Any:
    if _lane_block(arr):
        return lambda arr, i: _vload(arr, i)
    return lambda arr, i: arr[i]


@overload(lane_put, strict=False)
def _lane_put_ol(arr: Any, i: Any, v: Any) -> Any:
    if _lane_block(arr):
        return lambda arr, i, v: _vstore(arr, i, _as_vec(v))

    def impl(arr: Any, i: Any, v: Any) -> None:
        arr[i] = v
    return impl


@overload(lane_zero, strict=False)
def _lane_zero_ol(like: Any) -> Any:
    if _is_vec(like) or _lane_block(like):
        return lambda like: _splat(0.0)
    return lambda like: 0.0


@overload(where, strict=False)
def _where_ol(c: Any, a: Any, b: Any) -> Any:
    if isinstance(c, LaneMask):
        return lambda c, a, b: _select(c, _as_vec(a), _as_vec(b))
    return lambda c, a, b: a if c else b


@overload(lane_floor, strict=False)
def _lane_floor_ol(x: Any) -> Any:
    if _is_vec(x):
        return lambda x: _vfloor(x)
    return lambda x: np.floor(x)


@overload(lane_sqrt, strict=False)
def _lane_sqrt_ol(x: Any) -> Any:
    if _is_vec(x):
        return lambda x: _vsqrt(x)
    return lambda x: math.sqrt(x)


@intrinsic
def _vfloor_int(typingctx: Any, a: Any) -> Any:
    def codegen(context: Any, builder: Any, sig: Any, args: Any) -> Any:
        vt = ir.VectorType(ir.DoubleType(), LANES)
        fn = cgutils.get_or_insert_function(builder.module, ir.FunctionType(vt, [vt]), f"llvm.floor.v{LANES}f64")
        as_int = builder.fptosi(builder.call(fn, [args[0]]), ir.VectorType(ir.IntType(64), LANES))
        return builder.sitofp(as_int, vt)
    return VEC(VEC), codegen


@overload(lane_floor_int, strict=False)
def _lane_floor_int_ol(x: Any) -> Any:
    if _is_vec(x):
        return lambda x: _vfloor_int(x)
    return lambda x: math.floor(x)


@overload(lane_finite, strict=False)
def _lane_finite_ol(x: Any) -> Any:
    if _is_vec(x):
        return lambda x: _vfabs(x) < math.inf
    return lambda x: math.isfinite(x)


@overload(lane_all, strict=False)
def _lane_all_ol(m: Any) -> Any:
    if isinstance(m, LaneMask):
        return lambda m: _mall(m)
    return lambda m: bool(m)


@overload(lane_any, strict=False)
def _lane_any_ol(m: Any) -> Any:
    if isinstance(m, LaneMask):
        return lambda m: _many(m)
    return lambda m: bool(m)


@overload(lane_not, strict=False)
def _lane_not_ol(m: Any) -> Any:
    if isinstance(m, LaneMask):
        return lambda m: _mnot(m)
    return lambda m: not m



# ----------------------------------------------------------------------------- one lane of a block
# The seek loop's hand-over (:mod:`vsme.simulate.loop`) reads and writes one lane of a
# state block at a time: ``arr[row, lane]`` of a 2-D block, ``arr[row]`` of a 1-D state
# array (one lane: ``lane`` is 0).
def lane_count(arr: Any) -> int:
    """Lanes of a state array: ``arr.shape[1]`` (2-D block) or 1 (1-D)."""
    return int(arr.shape[1]) if np.ndim(arr) == 2 else 1


def cell(arr: Any, row: int, lane: int) -> Any:
    """``arr[row, lane]`` of a 2-D block, ``arr[row]`` of a 1-D state array."""
    return arr[row, lane] if np.ndim(arr) == 2 else arr[row]


def set_cell(arr: Any, row: int, lane: int, v: Any) -> None:
    """Write ``arr[row, lane]`` (2-D) or ``arr[row]`` (1-D)."""
    if np.ndim(arr) == 2:
        arr[row, lane] = v
    else:
        arr[row] = v


def clear_lane(arr: Any, lane: int) -> None:
    """Zero every row of one lane: ``arr[:, lane]`` (2-D) or all of a 1-D array."""
    if np.ndim(arr) == 2:
        arr[:, lane] = 0.0
    else:
        arr[:] = 0.0


def _two_d(arr: Any) -> bool:
    return isinstance(arr, types.Array) and arr.ndim == 2


@overload(lane_count, strict=False)
def _lane_count_ol(arr: Any) -> Any:
    if _two_d(arr):
        return lambda arr: arr.shape[1]
    return lambda arr: 1


@overload(cell, strict=False)
def _cell_ol(arr: Any, row: Any, lane: Any) -> Any:
    if _two_d(arr):
        return lambda arr, row, lane: arr[row, lane]
    return lambda arr, row, lane: arr[row]


@overload(set_cell, strict=False)
def _set_cell_ol(arr: Any, row: Any, lane: Any, v: Any) -> Any:
    if _two_d(arr):
        def impl2(arr: Any, row: Any, lane: Any, v: Any) -> None:
            arr[row, lane] = v
        return impl2

    def impl1(arr: Any, row: Any, lane: Any, v: Any) -> None:
        arr[row] = v
    return impl1


@overload(clear_lane, strict=False)
def _clear_lane_ol(arr: Any, lane: Any) -> Any:
    if _two_d(arr):
        def impl2(arr: Any, lane: Any) -> None:
            for q in range(arr.shape[0]):
                arr[q, lane] = 0.0
        return impl2

    def impl1(arr: Any, lane: Any) -> None:
        for q in range(arr.shape[0]):
            arr[q] = 0.0
    return impl1
