"""The controller as C in fixed point: 32-bit signals, 64-bit products, no floating point.

The arithmetic of :func:`vsme.runtime.kernel.step` with every sum of products a
:class:`~vsme.codegen.fixed.Dot` (formats from the range analysis of
:mod:`vsme.codegen.fixed`), positions as offsets from the target track (as the
``float`` build, :mod:`vsme.codegen.emit_real`), and the soft sign of the
discontinuous term ``e / (|e| + delta)`` as a 32-bit division after normalising the
denominator below 2^15 (a quotient in Q15). The seek start needs no floating point
either: the reference's length in updates ``D = T / Tm`` is an integer square root
(Q16) of a Q32 constant times the distance in tracks, ``1 / D`` a shift-and-subtract
division (Q30), and the minimum-jerk polynomial runs in Q30 on ``tau = j / D``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._errors import ParameterError
from ..runtime import params as P
from .c_text import RESET_COUNTERS, OpCount, banner, frame_loop_head, header, lit_double, sim_functions
from .emit_real import check_translation
from .fixed import CURRENT_RANGE, MARGIN, Dot, Fmt, choose_frac, make_fmt
from .ranges import Extremes
from .spec import ControllerSpec

__all__ = ["FixedDesign", "design_fixed", "emit_fixed"]


@dataclass
class FixedDesign:
    """The formats and sums of one fixed-point controller (what ``vsme codegen`` prints)."""

    fmts: dict[str, Fmt]
    dots: dict[str, Dot]
    xhat_dots: list[list[Dot]]
    pos_guard: int
    xd_frac: int
    c2_q32: int
    dmin_q16: int
    dmax_tracks: int
    delta_code: int
    gate_code: int
    extremes: Extremes

    def formats_table(self) -> list[dict[str, Any]]:
        """One row per fixed-point format (signal, Q format, LSB, range, source)."""
        return [f.row() for k, f in self.fmts.items() if k != "x0"]

    def coefficient_errors(self) -> dict[str, float]:
        """Largest relative quantisation error of a coefficient, per sum."""
        out = {name: d.rel_error() for name, d in self.dots.items()}
        out["xhat (L, Theta_b, Theta_d)"] = max((d.rel_error() for row in self.xhat_dots for d in row), default=0.0)
        return out


def design_fixed(spec: ControllerSpec, ext: Extremes) -> FixedDesign:
    """Choose every format and quantise every coefficient (raises ParameterError naming the
    configuration key when a format cannot hold the design)."""
    check_translation(spec, "fixed")
    if spec.has_lag:
        # the key that made the lag state: a modelled delay, else the actuator's design model
        key = "estimator.model_delay" if spec.model_delay_s > 0.0 else "plant.design_model"
        raise ParameterError(key, "--precision fixed does not generate a design whose third state "
                             "takes the reference current (the modelled delay's lag state, or the actuator's output of "
                             "[plant] design_model = \"actuator\"); use --precision double or float")
    s = spec.scalar
    n, r = spec.n, spec.r
    n_plant = n - int(s(P.P_LAG))
    N = spec.codes_per_track
    pes_si = spec.pes_lsb_tracks * spec.track_rad
    fs = spec.dac_full_scale_a
    dac_si = spec.dac_lsb_a
    dmax = int(math.floor(1.25 * spec.stroke_tracks))
    pos = make_fmt("position (estimate, measurement, innovation, reference)", "PES code", pes_si, dmax * N * pes_si,
                   "worst case: 1.25 x the stroke", "drive.stroke_tracks")
    if pos.frac < 0:
        raise ParameterError("drive.stroke_tracks", f"a 32-bit position of {dmax} tracks in PES codes ({N} per track) "
                             "does not fit: shorten the stroke or use fewer ADC codes per track")
    # the reference: D = T / Tm updates, X / D codes per update
    if spec.rigid_a0 != 0.0 or spec.rigid_a1 != 0.0:
        raise ParameterError("drive", f"--precision fixed has the free rigid body's seek duration rule only; this "
                             f"drive's rigid body has stiffness {spec.rigid_a0:.4g} 1/s^2 and damping "
                             f"{spec.rigid_a1:.4g} 1/s ([drive] spring_hz, or the rigid-body pole of a transfer "
                             "function or state space); use --precision double or float")
    c = 10.0 / math.sqrt(3.0) * spec.track_rad / (spec.duration_den * spec.Tm**2)
    c2 = int(round(c * 2.0**32))
    if c2 <= 0 or c2 * dmax >= 2**62:
        raise ParameterError("seek.current_margin", f"the seek duration rule's constant ({c:.3g} updates^2 per track) "
                             "does not fit the fixed-point square root")
    dmin = spec.min_time_s / spec.Tm
    d_full = max(math.sqrt(c * dmax), dmin)
    if d_full * 2.0**16 >= 2.0**47:
        raise ParameterError("seek.min_time_s", "the longest seek is too many updates for the fixed-point reference")
    xd_max = dmax * N * 2.0**pos.frac / d_full
    xd_frac = min(30, choose_frac(1.05 * xd_max, "the reference's X / D", "drive.stroke_tracks"))
    vref = 1.875 * xd_max * pos.lsb / spec.Tm
    fmts: dict[str, Fmt] = {"pos": pos}
    src = f"simulated x {MARGIN:g} ({ext.seeks} seeks replayed)"
    for k in range(n):
        if k == 0:
            fmts["x0"] = pos
        elif k == 1 and n_plant >= 2:
            b = max(vref, ext.x[1]) * MARGIN
            fmts["x1"] = make_fmt("velocity (estimate, reference)", "rad/s", 1.0, b,
                                  f"max(fastest reference, replay) x {MARGIN:g}", "drive.vcm_gain")
        elif k >= n_plant:
            fmts[f"x{k}"] = make_fmt(f"lag state {k} (past current)", "DAC code", dac_si, 2.0 * fs, "2 x the DAC range",
                                     "drive.dac_full_scale_a")
        else:
            fmts[f"x{k}"] = make_fmt(f"state {k}", "SI", 1.0, max(ext.x[k], 1e-30) * MARGIN, src, "plant.A")
    fmts["z"] = make_fmt("zhat, zbar (integral state)", "DAC code", dac_si, max(fs, MARGIN * ext.zhat),
                         f"max(DAC range, replay x {MARGIN:g})", "vsm.gamma")
    law = int(s(P.P_LAW))
    kappa = s(P.P_GAIN_UNC) * fs if law == 1 else (s(P.P_GAMMA) * fmts["z"].range_si if law == 2 else fs)
    v_live = law != 0 and kappa > 0.0
    fmts["v"] = make_fmt("v, v', kappa (discontinuous term)", "DAC code", dac_si, max(2.0 * kappa, dac_si),
                         "2 x the bound of kappa", "vsm.gain_uncertainty" if law == 1 else "vsm.gamma")
    fmts["u"] = make_fmt("current before the DAC, notch states", "DAC code", dac_si, CURRENT_RANGE * fs,
                         f"{CURRENT_RANGE:g} x the DAC range (saturates beyond)", "drive.dac_full_scale_a")
    dac = Fmt("DAC code", "DAC code", dac_si, 0, fs, "the DAC")
    xd = Fmt(
        "reference X / D (per update)", "position code", pos.lsb, xd_frac, xd_max * pos.lsb, "worst case: full stroke"
    )
    fx = [fmts[f"x{k}"] for k in range(n)]
    vel = fx[1] if n > 1 else pos
    Phi, Gam, C, L = spec.array("Phi"), spec.array("Gam"), spec.array("C"), spec.array("L")
    Tb, Td, Keq, G, NT = spec.array("Tb"), spec.array("Td"), spec.array("Keq"), spec.array("G"), spec.array("N")
    dots: dict[str, Dot] = {}
    dots["pred"] = Dot("C xbar", pos, [(float(C[k]), fx[k], f"st->xbar[{k}]") for k in range(n)], "plant.C")
    cl0 = sum(float(C[k]) * float(L[0, k]) for k in range(n))
    if s(P.P_IVC) != 0.0 and cl0 != 0.0:
        for k in range(n):
            dots[f"ivc{k}"] = Dot(f"initial-value compensation of state {k}", fx[k],
                                  [(1.0, fx[k], f"st->xbar[{k}]"), (float(L[0, k]) / cl0, pos, "innov")],
                                  "vsm.initial_value_compensation")
    dots["zhat"] = Dot("zbar + K e", fmts["z"], [(1.0, fmts["z"], "st->zbar"), (s(P.P_K), pos, "innov")],
                       "estimator.integral_hz")
    if law == 1:
        dots["kappa"] = Dot("kappa = g |u|", fmts["v"], [(s(P.P_GAIN_UNC), dac, "abs32(st->ulast)")],
                            "vsm.gain_uncertainty")
    elif law == 2:
        dots["kappa"] = Dot("kappa = gamma |zhat|", fmts["v"], [(s(P.P_GAMMA), fmts["z"], "abs32(zhat)")], "vsm.gamma")
    a = s(P.P_ALP)
    if law != 0:
        dots["lowpass"] = Dot(
            "v = a v + (1 - a) v'",
            fmts["v"],
            [(a, fmts["v"], "st->v"), (1.0 - a, fmts["v"], "vprime")],
            "vsm.lowpass_hz",
        )
    xhat_dots: list[list[Dot]] = []
    for k in range(n):
        def row(i: int, cap: int | None = None, k: int = k) -> Dot:  # noqa: ARG001  (the row builders' signature)
            terms = [(1.0, fx[k], f"st->xbar[{k}]"), (float(L[i, k]), pos, "st->innov"),
                     (float(Tb[k]), fmts["z"], "st->zhat")]
            if v_live:  # v is identically 0 without a law or with a zero bound of kappa (Eq. 42, gamma = 0)
                terms.append((float(Td[k]), fmts["v"], "st->v"))
            d = Dot(f"xhat[{k}]", fx[k], terms, "estimator.bandwidth_hz")
            return d
        rows = [row(i) for i in range(r)]
        smin = min(d.shift for d in rows)
        xhat_dots.append([_at_shift(d, smin) for d in rows])
    gg, al = s(P.P_GGI), s(P.P_ALPHA)
    terms = [(float(Keq[k]), fx[k], f"st->xhat[{k}]") for k in range(n)]
    tie = [0]
    if s(P.P_DCOMP) != 0.0:
        terms.append((-s(P.P_DCOMP), fmts["z"], "st->zhat"))
    tie.append(len(terms))
    terms.append((gg * float(G[0]), pos, "rpn"))
    tie.append(len(terms))
    terms.append((-gg * al * float(G[0]), pos, "rp"))
    if n > 1:
        terms += [(gg * float(G[1]), vel, "rvn"), (-gg * al * float(G[1]), vel, "rv")]
    dots["u"] = Dot("u = K_eq xhat + feed-forward", fmts["u"], terms, "regulator.cutoff_hz", tie=tie)
    for q in range(spec.n_notch):
        b0, b1, b2, a1, a2 = (float(x) for x in NT[q])
        u_ = fmts["u"]
        dots[f"notch{q}_y"] = Dot(
            f"notch {q} output", u_, [(b0, u_, "u"), (1.0, u_, f"st->w[{2 * q}]")], "notch.filters"
        )
        dots[f"notch{q}_w0"] = Dot(f"notch {q} state 0", u_, [(b1, u_, "u"), (-a1, u_, "yv"),
                                                              (1.0, u_, f"st->w[{2 * q + 1}]")], "notch.filters")
        dots[f"notch{q}_w1"] = Dot(f"notch {q} state 1", u_, [(b2, u_, "u"), (-a2, u_, "yv")], "notch.filters")
    for k in range(n):
        dots[f"predict{k}"] = Dot(f"xbar[{k}] = Phi xhat + Gamma u", fx[k],
                                  [(float(Gam[k]), dac, "code")] +
                                  [(float(Phi[k, m]), fx[m], f"st->xhat[{m}]") for m in range(n)], "drive.sampling_hz")
    dots["vref"] = Dot("reference velocity", vel, [(1.0 / spec.Tm, xd, "vx")], "drive.sampling_hz")
    delta_code = max(1, int(round(s(P.P_DELTA) / pos.lsb)))
    gate_code = int(round(s(P.P_GATE_INNOV) / pos.lsb)) if s(P.P_GATE_INNOV) > 0.0 else 0
    return FixedDesign(
        fmts=fmts,
        dots=dots,
        xhat_dots=xhat_dots,
        pos_guard=pos.frac,
        xd_frac=xd_frac,
        c2_q32=c2,
        dmin_q16=int(round(dmin * 2.0**16)),
        dmax_tracks=dmax,
        delta_code=delta_code,
        gate_code=gate_code,
        extremes=ext,
    )


def _at_shift(d: Dot, shift: int) -> Dot:
    """The same sum with a smaller shift (a common shift of a table of rows)."""
    if d.shift == shift:
        return d
    d.shift = shift
    d.codes = [int(np.floor(x * 2.0**shift + 0.5)) for x in d.ratios]
    return d


def _helpers(g: str, need_abs: bool) -> str:
    abs32 = """static int32_t abs32(int32_t x)
{
    return x < 0 ? -x : x;
}

""" if need_abs else ""
    return f"""/* Arithmetic right shift is assumed for negative integers (implementation-defined in
   C99; GCC, Clang and the ARM compilers shift arithmetically): checked here. */
typedef char {g}_arithmetic_shift_check[((-3 >> 1) == -2) ? 1 : -1];

/* Saturate to +-(2^31 - 1). */
static int32_t sat32(int64_t x)
{{
    return x > INT64_C(2147483647) ? INT32_C(2147483647)
         : (x < -INT64_C(2147483647) ? -INT32_C(2147483647) : (int32_t)x);
}}

/* Round to nearest (half up) and shift right by s >= 1. */
static int64_t rsh(int64_t x, int s)
{{
    return (x + ((int64_t)1 << (s - 1))) >> s;
}}

{abs32}/* floor(sqrt(x)), bit by bit. */
static uint64_t isqrt64(uint64_t x)
{{
    uint64_t res = 0u, bit = (uint64_t)1 << 62;
    while (bit > x) {{
        bit >>= 2;
    }}
    while (bit != 0u) {{
        if (x >= res + bit) {{
            x -= res + bit;
            res = (res >> 1) + bit;
        }} else {{
            res >>= 1;
        }}
        bit >>= 2;
    }}
    return res;
}}

/* floor(num / den), den > 0, by shift and subtract (no division instruction or helper). */
static uint64_t udiv64(uint64_t num, uint64_t den)
{{
    uint64_t quo = 0u, rem = 0u;
    int k;
    for (k = 63; k >= 0; --k) {{
        rem = (rem << 1) | ((num >> k) & 1u);
        if (rem >= den) {{
            rem -= den;
            quo |= (uint64_t)1 << k;
        }}
    }}
    return quo;
}}
"""


def emit_fixed(spec: ControllerSpec, fd: FixedDesign, prefix: str) -> tuple[str, str, OpCount]:
    """Generate ``(header, source, operation counts per frame)`` of a fixed-point design."""
    g, G = prefix, prefix.upper()
    n, r, nn = spec.n, spec.r, spec.n_notch
    s = spec.scalar
    N = spec.codes_per_track
    law = int(s(P.P_LAW))
    integral = s(P.P_INTEGRAL) != 0.0
    ops = OpCount()
    f = fd.fmts
    d = fd.dots
    fmt_lines = [f"{x.name}: {x.q} (LSB {x.lsb:.4g} SI, range +-{x.range_si:.4g}, needed {x.bound_si:.4g}: {x.source})"
                 for x in f.values() if x is not f.get("x0")]
    extra = ["Fixed point: int32 signals, int64 products, round to nearest (half up), saturation at +-(2^31 - 1).",
             *fmt_lines]
    fields = [
        f"int32_t xbar[{G}_N];   /* predicted state of the next update (formats: {G}_X_LSB_*) */",
        f"int32_t xhat[{G}_N];   /* estimate of the last update */",
        "int32_t zbar, zhat;    /* integral state (Z format) */",
        "int32_t innov;         /* innovation of the last frame (position format) */",
        "int32_t v;             /* low-passed discontinuous term (V format) */",
        "int32_t ulast;         /* DAC code of the last update */",
        f"int32_t w[{max(1, 2 * nn)}];          /* notch sections (U format) */",
        "int32_t seek_x;        /* seek distance (position format) */",
        f"int32_t xd;            /* seek distance per reference update (Q{31 - fd.xd_frac}.{fd.xd_frac} PES codes) */",
        "uint32_t inv;          /* 1 / D (Q30), D: reference length in updates */",
        "uint64_t dn;           /* D (Q16) */",
        "int32_t rp_next, rv_next;  /* reference at the next update */",
        f"int32_t ext[2 * ({G}_R + 1)];  /* external reference of the next frame ({g}_follow) */",
        "int32_t origin, target;  /* the seek's start and target tracks */",
        "int32_t mode;           /* 1 seek, 0 settle, 2 following an external reference */",
        "int32_t settle_frames;  /* frames since the seek mode ended (saturates) */",
        "uint32_t j;             /* control updates since the seek started (saturates) */",
        "uint64_t saturated;     /* bit i: update i of the last frame clipped at the DAC range */",
        "int32_t fault;          /* always 0 in fixed point (saturating arithmetic) */",
        "uint32_t gain_q16;      /* calibrated VCM gain over nominal (1/65536, 0.5 to 1; " + g + "_calibrate) */",
        f"#ifdef {G}_DIAGNOSTICS",
        f"double diag_xhat[{G}_R * {G}_N];",
        "#endif",
    ]
    macros = [
        f"#define {G}_POS_LSB_RAD {lit_double(f['pos'].lsb)}  /* position format, one code (rad) */",
        f"#define {G}_VEL_LSB_RAD_S {lit_double(f['x1'].lsb if n > 1 else f['pos'].lsb)}  /* velocity format (rad/s) "
        "*/",
        f"#define {G}_MAX_SEEK_TRACKS {fd.dmax_tracks}L  /* longer seeks are cut to this */",
    ]
    hdr = header(spec, "fixed", prefix, "int32_t", fields,
                 f"int32_t codes of {G}_POS_LSB_RAD rad and {G}_VEL_LSB_RAD_S rad/s", macros)
    hdr = hdr.replace(banner(spec, "fixed", g + ".h"), banner(spec, "fixed", g + ".h", extra))
    one30 = "((uint64_t)1 << 30)"
    half30 = "((uint64_t)1 << 29)"
    out = [banner(spec, "fixed", g + ".c", extra), f'#include "{g}.h"\n', _helpers(g, law != 0 or fd.gate_code > 0)]
    out.append(f"""/* Minimum-jerk reference at update jj of the seek, relative to the target: position
   -X (1 - tau)^3 (1 + 3 tau + 6 tau^2), velocity X / T 30 tau^2 (1 - tau)^2, tau = jj / D. */
static void {g}_ref(const {g}_state *st, uint32_t jj, int32_t *pos, int32_t *vel)
{{
    uint64_t tau, q, q2, q3, poly, fr, t2, gv;
    int64_t vx;
    if (jj == 0u) {{
        *pos = sat32(-(int64_t)st->seek_x);
        *vel = 0;
        return;
    }}
    if (((uint64_t)jj << 16) >= st->dn) {{
        *pos = 0;
        *vel = 0;
        return;
    }}
    tau = (uint64_t)jj * (uint64_t)st->inv;
    if (tau > {one30}) {{
        tau = {one30};
    }}
    q = {one30} - tau;
    q2 = (q * q + {half30}) >> 30;
    q3 = (q2 * q + {half30}) >> 30;
    poly = {one30} + 3u * tau + ((6u * tau * tau + {half30}) >> 30);
    fr = (q3 * poly + {half30}) >> 30;
    *pos = sat32(-rsh((int64_t)st->seek_x * (int64_t)fr, 30));
    t2 = (tau * tau + {half30}) >> 30;
    gv = 30u * ((t2 * q2 + {half30}) >> 30);
    vx = rsh((int64_t)st->xd * (int64_t)gv, 30);
    *vel = {d['vref'].c_expr()};
}}
""")
    ops(mul=14 * r, add=10 * r)
    out.append(f"""void {g}_init({g}_state *st)
{{
    int32_t k;
    for (k = 0; k < {G}_N; ++k) {{
        st->xbar[k] = 0;
        st->xhat[k] = 0;
    }}
    for (k = 0; k < {max(1, 2 * nn)}; ++k) {{
        st->w[k] = 0;
    }}
    for (k = 0; k < 2 * ({G}_R + 1); ++k) {{
        st->ext[k] = 0;
    }}
    st->zbar = st->zhat = st->innov = st->v = st->ulast = 0;
    st->seek_x = st->xd = 0;
    st->inv = 0u;
    st->dn = 0u;
    st->rp_next = st->rv_next = 0;
    st->gain_q16 = 65536u;
{RESET_COUNTERS}}}

void {g}_calibrate({g}_state *st, uint32_t gain_q16)
{{
    /* at least 0.5: the duration's product c |X| / g stays within 63 bits */
    st->gain_q16 = gain_q16 > 65536u ? 65536u : (gain_q16 < 32768u ? 32768u : gain_q16);
}}

void {g}_start_seek({g}_state *st, int32_t target_track)
{{
    int64_t dist = (int64_t)target_track - (int64_t)st->target;
    int64_t x;
    uint64_t dn;
    if (dist > {G}_MAX_SEEK_TRACKS) {{
        dist = {G}_MAX_SEEK_TRACKS;
    }} else if (dist < -{G}_MAX_SEEK_TRACKS) {{
        dist = -{G}_MAX_SEEK_TRACKS;
    }}
    st->origin = st->target;
    st->target = (int32_t)((int64_t)st->origin + dist);
    x = dist * {N}L * {2 ** fd.pos_guard}L;
    st->seek_x = (int32_t)x;
    st->xbar[0] = sat32((int64_t)st->xbar[0] - x);  /* re-base the estimate on the new target */
    dn = (uint64_t){fd.c2_q32}u * (uint64_t)(dist < 0 ? -dist : dist);
    if (st->gain_q16 < 65536u) {{
        dn = udiv64(dn, (uint64_t)st->gain_q16) << 16;  /* D^2 / g: the reference of the calibrated gain */
    }}
    dn = isqrt64(dn);
    if (dn < (uint64_t){fd.dmin_q16}u) {{
        dn = (uint64_t){fd.dmin_q16}u;
    }}
    st->dn = dn;
    st->inv = dn >= ((uint64_t)1 << 16) ? (uint32_t)udiv64((uint64_t)1 << 46, dn) : 0u;
    st->xd = sat32(rsh(x * (int64_t)st->inv, {30 - fd.xd_frac}));
    st->mode = 1;
    st->j = 0u;
    {g}_ref(st, 0u, &st->rp_next, &st->rv_next);
}}

void {g}_follow({g}_state *st, const {g}_real pos[{G}_R + 1], const {g}_real vel[{G}_R + 1])
{{
    int32_t k;
    for (k = 0; k <= {G}_R; ++k) {{
        st->ext[k] = pos[k];
        st->ext[{G}_R + 1 + k] = vel[k];
    }}
    st->mode = 2;
}}
""")
    L_rows = ",\n".join("        {" + ", ".join(str(fd.xhat_dots[k][i].codes[1]) for k in range(n)) + "}"
                        for i in range(r))
    decl = ["int64_t q;", "int32_t y, rp, rv, rpn, rvn, pred, innov, zhat, u, code;", "int32_t i, seek;"]
    if integral:
        decl.append("int32_t hold;")
    if law != 0:
        decl += ["int32_t kappa, vprime, ratio;", "int64_t num, den;"]
    if nn:
        decl.append("int32_t yv;")
    out.append(f"""void {g}_frame({g}_state *st, int32_t track, int32_t pes_code, int32_t dac_codes[{G}_R])
{{
    static const int32_t LQ[{G}_R][{G}_N] = {{
{L_rows}
    }};
    {(chr(10) + '    ').join(decl)}
    q = ((int64_t)track - (int64_t)st->target) * {N}L + (int64_t)pes_code;
    y = sat32(q * {2 ** fd.pos_guard}L);
{frame_loop_head(G)}            rp = st->rp_next;
            rv = st->rv_next;
            {g}_ref(st, st->j + 1u, &st->rp_next, &st->rv_next);
            rpn = st->rp_next;
            rvn = st->rv_next;
            seek = ((uint64_t)st->j << 16) < st->dn;
            st->mode = seek;
            if (st->j < 0xFFFFFFF0u) {{
                st->j += 1u;
            }}
        }}
        if (i == 0) {{
            pred = {d['pred'].c_expr()};
            innov = sat32((int64_t)y - (int64_t)pred);
            if (seek) {{
                st->settle_frames = 0;
            }} else {{
                if (st->settle_frames < 0x7FFFFFFF) {{
                    st->settle_frames += 1;
                }}""")
    ops(mul=2, add=2)
    ops(*d["pred"].ops())
    ops(add=1)
    if "ivc0" in d:
        out.append("                if (st->settle_frames == 1) {")
        for k in range(n):
            out.append(f"                    st->xbar[{k}] = {d[f'ivc{k}'].c_expr()};")
            ops(*d[f"ivc{k}"].ops())
        out.append("                    innov = 0;\n                }")
    out.append("            }\n            st->innov = innov;\n            zhat = 0;")
    if integral:
        out.append("            hold = 0;")
        if s(P.P_GATE) != 0.0:
            out.append("            if (seek) {\n                hold = 1;\n            }")
        out.append(f"            if (!seek && st->settle_frames <= {int(s(P.P_RELEASE_FRAMES))}) {{\n"
                   "                hold = 1;\n            }")
        if fd.gate_code > 0:
            out.append(f"            if (abs32(innov) > {fd.gate_code}) {{\n                hold = 1;\n            }}")
        out.append(f"            zhat = hold ? st->zbar : {d['zhat'].c_expr()};")
        ops(*d["zhat"].ops())
    out.append("            st->zhat = zhat;")
    if law != 0:
        sign = "" if s(P.P_SIGN) > 0 else "-"
        out.append(f"""            kappa = {d['kappa'].c_expr()};
            /* v' = kappa e / (|e| + delta): the quotient in Q15, by a 32-bit division */
            den = (int64_t)abs32(innov) + {fd.delta_code};
            num = innov;
            while (den > 32767) {{
                den >>= 1;
                num >>= 1;
            }}
            ratio = (int32_t)(num * 32768) / (int32_t)den;
            vprime = {sign}sat32(rsh((int64_t)kappa * (int64_t)ratio, 15));
            st->v = {d['lowpass'].c_expr()};""")
        ops(*d["kappa"].ops())
        ops(mul=2, add=2, div=1)
        ops(*d["lowpass"].ops())
    out.append("            st->zbar = zhat;\n        }")
    for k in range(n):
        d0 = fd.xhat_dots[k][0]
        codes = [str(d0.codes[0]), f"LQ[i][{k}]"] + [str(c) for c in d0.codes[2:]]
        out.append(f"        st->xhat[{k}] = {d0.c_expr(codes)};")
        mul_, add_ = d0.ops()
        ops(mul=mul_ * r, add=add_ * r)
    out.append(f"#ifdef {G}_DIAGNOSTICS")
    for k in range(n):
        lsb = f[f"x{k}"].lsb
        extra_pos = f" + (double)st->target * {lit_double(spec.track_rad)}" if k == 0 else ""
        out.append(f"        st->diag_xhat[i * {G}_N + {k}] = (double)st->xhat[{k}] * {lit_double(lsb)}{extra_pos};")
    out.append("#endif")
    out.append(f"        u = {d['u'].c_expr()};")
    mul_, add_ = d["u"].ops()
    ops(mul=mul_ * r, add=add_ * r)
    for q in range(nn):
        out.append(f"""        yv = {d[f'notch{q}_y'].c_expr()};
        st->w[{2 * q}] = {d[f'notch{q}_w0'].c_expr()};
        st->w[{2 * q + 1}] = {d[f'notch{q}_w1'].c_expr()};
        u = yv;""")
        ops(mul=7 * r, add=7 * r)
    h = f["u"].frac
    rnd = f"(int32_t)rsh((int64_t)u, {h})" if h > 0 else "u"
    out.append(f"""        code = {rnd};  /* DAC rounding: to the nearest code */
        if (code > {G}_DAC_MAX_CODE) {{
            code = {G}_DAC_MAX_CODE;
            st->saturated |= (uint64_t)1 << i;
        }} else if (code < -{G}_DAC_MAX_CODE) {{
            code = -{G}_DAC_MAX_CODE;
            st->saturated |= (uint64_t)1 << i;
        }}
        dac_codes[i] = code;
        st->ulast = code;""")
    ops(add=r)
    for k in range(n):
        out.append(f"        st->xbar[{k}] = {d[f'predict{k}'].c_expr()};")
        mul_, add_ = d[f"predict{k}"].ops()
        ops(mul=mul_ * r, add=add_ * r)
    out.append("    }\n}\n")
    out.append(_sim_fixed(g, G, f, n))
    return hdr, "\n".join(out), ops


def _sim_fixed(g: str, G: str, f: dict[str, Fmt], n: int) -> str:
    """The simulation entry points of a ``PREFIX_DIAGNOSTICS`` build (fixed point; host only)."""
    vel = f["x1"] if n > 1 else f["pos"]
    pre = f"""#include <math.h>

static int32_t {g}_code(double x, double lsb)
{{
    double c = floor(x / lsb + 0.5);
    return c > 2147483647.0 ? INT32_C(2147483647) : (c < -2147483647.0 ? -INT32_C(2147483647) : (int32_t)c);
}}

"""
    return sim_functions(
        g,
        G,
        f"{g}_code({{x}}, {lit_double(f['pos'].lsb)})",
        f"{g}_code({{x}}, {lit_double(vel.lsb)})",
        f"(double)st->zhat * {lit_double(f['z'].lsb)}",
        f"(double)st->v * {lit_double(f['v'].lsb)}",
        pre,
    )
