"""``vsme fit``: a ``[drive]`` modal table fitted to a measured frequency response.

::

    vsme fit FRF.csv [--config CONFIG] [--modes N] [--band F1 F2] [--plot FILE.png] [--json]

``FRF.csv`` has the header ``frequency_hz,real,imag``: the plant from VCM current
(A) to head position (tracks). The configuration's ``[drive] tpi`` and
``arm_length_m`` convert tracks to rad of pivot angle. The command prints TOML: the
fit's summary as comments, then the ``[drive]`` keys (``vcm_gain``, ``delay_s``,
``modes`` and, when fitted, ``spring_hz``, ``spring_damping``), so that ``vsme fit
FRF.csv > drive.toml`` is a loadable configuration. ``--json`` prints one object
with the same content. The fit itself is :func:`vsme.plant.fit.fit_modal`.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any

from .._errors import ConfigError, ParameterError
from .._paths import output_file, show_path

__all__ = ["register", "run", "fit_json"]

#: Names of :func:`~vsme.plant.fit.fit_modal`'s parameters as the options that give them.
_OPTION = {"n_modes": "--modes", "band_hz": "--band", "f_hz": "FRF", "H": "FRF"}


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``fit`` parser."""
    p = sub.add_parser("fit", help="fit a [drive] modal table to a measured frequency response (CSV)",
                       description="Fit the modal form (rigid body with optional spring, resonances with real "
                                   "residues, input delay) to a frequency response from VCM current (A) to head "
                                   "position (tracks) and print the [drive] keys as TOML.")
    p.add_argument("frf", metavar="FRF", help="CSV file with the header frequency_hz,real,imag (tracks per A)")
    p.add_argument("--config", default=None, metavar="CONFIG",
                   help="TOML configuration whose [drive] tpi and arm_length_m convert tracks to rad "
                        "(default: the built-in preset)")
    p.add_argument("--modes", type=int, default=None, metavar="N",
                   help="resonances to keep (default: the fewest meeting 1 dB / 5 deg over the band)")
    p.add_argument("--band", type=float, nargs=2, default=None, metavar=("F1", "F2"),
                   help="fit only F1 <= f <= F2 (Hz; default: every point of the file)")
    p.add_argument("--plot", metavar="FILE.png", default=None, help="draw the Bode plot of the data and the fit")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of TOML")
    p.set_defaults(handler=run)


def _check(args: argparse.Namespace) -> None:
    """The options and the ``--plot`` path, before anything is read."""
    from ..plant.fit import MAX_MODES

    if args.modes is not None and not 0 <= args.modes <= MAX_MODES:
        raise ParameterError("--modes", f"must be 0..{MAX_MODES} resonances, got {args.modes}")
    if args.band is not None:
        lo, hi = args.band
        if not (math.isfinite(lo) and math.isfinite(hi)):
            raise ParameterError("--band", f"must be two finite frequencies (Hz), got {lo!r} {hi!r}")
        if not 0 < lo < hi:
            raise ParameterError("--band", f"must be 0 < F1 < F2 (Hz), got {lo:g} {hi:g}")
    if args.plot is not None:
        output_file(args.plot, "--plot", suffix=".png")


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def fit_json(res: Any, toml_text: str, tpi: float, arm_length_m: float) -> dict[str, Any]:
    """The JSON object of ``vsme fit --json`` (standard errors ``null`` where not determined)."""
    out: dict[str, Any] = {
        "vcm_gain": res.vcm_gain,
        "modes": [[m.frequency_hz, m.damping, m.gain] for m in res.modes],
        "delay_s": res.delay_s,
    }
    if res.has_spring:
        out["spring_hz"] = res.spring_hz
        out["spring_damping"] = res.spring_damping
    out.update({
        "max_mag_error_db": res.max_mag_error_db,
        "max_phase_error_deg": res.max_phase_error_deg,
        "rms_error": res.rms_error,
        "meets_criterion": res.meets_criterion,
        "band_hz": list(res.band_hz),
        "n_points": res.n_points,
        "n_candidates": res.n_candidates,
        "noise_level": res.noise_level,
        "std_errors": {
            "vcm_gain": _finite(res.vcm_gain_std),
            "delay_s": _finite(res.delay_std_s),
            "modes": [[_finite(v) for v in sd] for sd in res.mode_std],
            **({"spring_hz": _finite(res.spring_std[0]), "spring_damping": _finite(res.spring_std[1])}
               if res.has_spring else {}),
        },
        "tpi": tpi,
        "arm_length_m": arm_length_m,
        "toml": toml_text,
    })
    return out


def _check_fragment(toml_text: str) -> None:
    """The printed keys load as a configuration; a value out of its key's range is an error."""
    import tomllib

    from ..config.loader import parse_config

    try:
        parse_config(tomllib.loads(toml_text), source="<vsme fit>")
    except ConfigError as exc:
        raise ConfigError("FRF", f"the fitted {exc.name} is outside what a configuration accepts ({exc.reason}); "
                                 "is the response in tracks per A, and are [drive] tpi and arm_length_m (--config) "
                                 "those of the drive?") from None


def _sd(v: float) -> str:
    return f"{v:.2g}" if math.isfinite(v) else "?"


def uncertainty_lines(res: Any) -> list[str]:
    """TOML comment lines with each fitted value and its standard error (white-noise estimate)."""
    lines = ["# fitted values +- one standard error (for white noise and a model of this form):",
             f"#   vcm_gain {res.vcm_gain:.6g} +- {_sd(res.vcm_gain_std)} rad/(s^2 A), delay "
             f"{res.delay_s * 1e6:.5g} +- {_sd(res.delay_std_s * 1e6)} us"]
    if res.has_spring:
        lines.append(f"#   spring {res.spring_hz:.5g} +- {_sd(res.spring_std[0])} Hz, damping "
                     f"{res.spring_damping:.4g} +- {_sd(res.spring_std[1])}")
    for m, (sf, sz, sk) in zip(res.modes, res.mode_std, strict=True):
        lines.append(f"#   {m.frequency_hz:9.2f} +- {_sd(sf):7s} Hz   zeta {m.damping:.5f} +- {_sd(sz):7s}   "
                     f"k {m.gain:+.5f} +- {_sd(sk)}")
    return lines


def _phases_deg(H: Any, P: Any) -> tuple[Any, Any]:
    """Phases (deg) of the data ``H`` and the fit ``P`` on one branch: the fit's unwrapped
    along the grid (in ``(-360, 0]`` at the lowest frequency), the data's the fit's plus
    the wrapped difference of the two (so noise near +-180 deg does not jump a turn)."""
    import numpy as np

    ph = np.degrees(np.unwrap(np.angle(P)))
    ph -= 360.0 * np.ceil(ph[0] / 360.0)
    return ph + np.degrees(np.angle(H / P)), ph


def _plot(path: str, f: Any, H: Any, res: Any, track_rad: float) -> None:
    """Bode plot of the data (tracks/A) and the fit over the file's frequencies, the band
    shaded when it is narrower, and the fit's errors over the band."""
    from pathlib import Path

    import numpy as np

    from ..plant.fit import CRITERION_DB, CRITERION_DEG
    from ..report._style import _plt, _save

    plt = _plt()
    P = res.response(f) / track_rad
    lo, hi = res.band_hz
    fig, ax = plt.subplots(3, 1, figsize=(7, 8), sharex=True, gridspec_kw={"height_ratios": [3, 2, 1.4]})
    ax[0].semilogx(f, 20 * np.log10(np.abs(H)), ".", ms=2.5, color="0.5", label="data")
    ax[0].semilogx(f, 20 * np.log10(np.abs(P)), "-", lw=0.9, color="C0", label="fit")
    ax[0].set_ylabel("magnitude (dB, tracks/A)")
    ax[0].legend(loc="best")
    ph_data, ph_fit = _phases_deg(H, P)
    ax[1].semilogx(f, ph_data, ".", ms=2.5, color="0.5")
    ax[1].semilogx(f, ph_fit, "-", lw=0.9, color="C0")
    ax[1].set_ylabel("phase (deg, unwrapped)")
    lo_p, hi_p = min(ph_data.min(), ph_fit.min()), max(ph_data.max(), ph_fit.max())
    step = 90.0 * max(1, int(np.ceil((hi_p - lo_p) / 720.0)))  # at most about 8 ticks, multiples of 90 deg
    ax[1].set_yticks(np.arange(step * np.floor(lo_p / step), hi_p + step, step))
    band = (f >= lo) & (f <= hi)
    q = P[band] / H[band]
    ax[2].semilogx(f[band], np.degrees(np.angle(q)) / (CRITERION_DEG / CRITERION_DB), lw=0.7, color="C3",
                   label=f"phase (deg / {CRITERION_DEG / CRITERION_DB:g})")
    ax[2].semilogx(f[band], 20 * np.log10(np.abs(q)), lw=0.7, color="C0", label="magnitude (dB)")
    for y in (-CRITERION_DB, CRITERION_DB):
        ax[2].axhline(y, color="0.4", lw=0.8, ls="--")
    ax[2].set_ylabel(f"fit error (criterion {CRITERION_DB:g} dB, {CRITERION_DEG:g} deg)", fontsize=8)
    ax[2].legend(loc="upper left", fontsize=7, ncol=2)
    ax[2].set_xlabel("frequency (Hz)")
    for a in ax:
        a.grid(True, which="both", alpha=0.3)
        if lo > f[0] or hi < f[-1]:
            a.axvspan(lo, hi, color="C1", alpha=0.08, lw=0)
    ax[0].set_title(f"{len(res.modes)} resonances{', spring' if res.has_spring else ''}: "
                    f"{res.max_mag_error_db:.2g} dB / {res.max_phase_error_deg:.2g} deg max error "
                    f"over {lo:g}-{hi:g} Hz")
    _save(fig, Path(path), "--plot")


def run(args: argparse.Namespace) -> int:
    _check(args)
    from ..config.loader import load_config
    from ..plant.drive import track_pitch_rad
    from ..plant.fit import CRITERION_DB, CRITERION_DEG, fit_modal, fit_toml, read_frf

    try:
        cfg = load_config(args.config)
    except ConfigError as exc:
        if exc.name != "config":
            raise
        raise ConfigError("--config", exc.reason) from None  # the file is this command's option
    tpi, arm = float(cfg.drive.tpi), float(cfg.drive.arm_length_m)
    track_rad = track_pitch_rad(tpi, arm)
    f, H = read_frf(args.frf)
    if args.band is not None and (args.band[0] < f[0] or args.band[1] > f[-1]):
        raise ParameterError("--band", f"{args.band[0]:g}-{args.band[1]:g} Hz is outside the data of "
                                       f"{show_path(args.frf)} ({f[0]:g}-{f[-1]:g} Hz)")
    try:
        res = fit_modal(f, H * track_rad, n_modes=args.modes,
                        band_hz=None if args.band is None else (args.band[0], args.band[1]))
    except ParameterError as exc:
        raise ParameterError(_OPTION.get(exc.name, exc.name), exc.reason) from None
    text = fit_toml(res, tpi=tpi, arm_length_m=arm)
    _check_fragment(text)
    if args.plot is not None:
        _plot(args.plot, f, H, res, track_rad)
    if args.json:
        sys.stdout.write(json.dumps(fit_json(res, text, tpi, arm), allow_nan=False) + "\n")
    else:
        head, _, frag = text.partition("[drive]\n")
        sys.stdout.write(head + "\n".join(uncertainty_lines(res)) + "\n[drive]\n" + frag)
    if not res.meets_criterion:
        sys.stderr.write(f"vsme fit: warning: the fit misses the {CRITERION_DB:g} dB / {CRITERION_DEG:g} deg "
                         f"criterion ({res.max_mag_error_db:.3g} dB, {res.max_phase_error_deg:.3g} deg over the "
                         "band); try --modes, --band, or a finer frequency grid\n")
    return 0
