"""``vsme reproduce``: run the paper's Section 3 on the simulated drive and write a report.

Writes ``DIR/report.html`` (self-contained apart from the PNG figures beside it),
``DIR/report.md``, the figures and ``DIR/results.json``; prints where they are and the
verdict of every finding. The simulation stack is imported only when the command runs.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

__all__ = ["register", "run"]


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``reproduce`` parser."""
    p = sub.add_parser("reproduce", help="reproduce the paper's Section 3 (Figs. 4-12) and write a report",
                       description="Run the paper's experiments (Figs. 4-12) on the simulated drive and write "
                                   "DIR/report.html, DIR/report.md, the figures and DIR/results.json.")
    p.add_argument("config", nargs="?", help="TOML configuration (default: built-in preset)")
    p.add_argument("--quick", action="store_true",
                   help="fewer seeks and shorter records, same experiments (a few minutes)")
    p.add_argument("--out", default="out/reproduce", metavar="DIR", help="output directory (default: out/reproduce)")
    p.add_argument("--recalibrate", action="store_true",
                   help="redo the special-scale calibration, the delta rule and the gamma tuning first")
    p.add_argument("--quiet", action="store_true", help="no progress (bar on a terminal, lines in a log)")
    p.add_argument("--allow-unstable", action="store_true",
                   help="run even if the drive loop is unstable at a gain factor of [design_population] "
                        "gain_factor or of the seeks run (see vsme design)")
    p.add_argument("--controller", default="python", metavar="KIND",
                   help="controller in the loop: python (default), c-double, c-float or c-fixed (the generated C)")
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Handler of ``vsme reproduce``; returns the exit status (0)."""
    from .._errors import ParameterError, StorageError, VsmeError
    from .._paths import describe_os_error, output_dir, show_path
    from ..codegen.spec import CONTROLLERS
    from ..config.loader import load_config
    from ..experiments.runner import run_reproduction
    from ..report.writer import verdict

    if args.controller not in CONTROLLERS:
        raise ParameterError("--controller", f"must be one of {', '.join(CONTROLLERS)}, got {args.controller[:40]!r}")
    cfg = load_config(args.config)
    if not args.allow_unstable:
        from ..simulate.system import SeekSystem, refuse_unstable

        system = SeekSystem.from_config(cfg)
        rp = cfg.reproduce
        refuse_unstable(system, cfg, ["vsme", "conventional"],
                        gains=[(float(g), "[reproduce] sensitivity_gain") for g in rp.sensitivity_gain]
                        + [(float(rp.sin_gain_factor), "[reproduce] sin_gain_factor"),
                           (float(rp.seek8_gain_factor), "[reproduce] seek8_gain_factor")])
    output_dir(args.out, "--out")
    show = not args.quiet  # a bar on a terminal, a line every few seconds in a log
    try:
        res = run_reproduction(cfg, out=args.out, quick=args.quick, recalibrate=args.recalibrate, progress=show,
                               controller=args.controller)
    except OSError as exc:
        if isinstance(exc, VsmeError):
            raise
        where = show_path(exc.filename) if exc.filename else show_path(args.out)
        raise StorageError("--out", f"cannot write {where} ({describe_os_error(exc)})") from None
    w = sys.stdout.write
    w(f"report: {args.out}/report.html  (also report.md, results.json, {len(res['figures'])} figures)\n")
    for f in res["findings"]:
        w(f"  [{verdict(f['holds'], f.get('applicable', True)):>14}] {f['figure']}: {f['claim']}\n")
    for line in robustness_lines(res["robustness"]):
        w(line + "\n")
    if res.get("track_following"):
        from ..report.follow_sections import follow_answer

        w(f"track following (does the VS term cost TMR?): {follow_answer(res['track_following'])}\n")
    if args.controller != "python":
        w(f"controller: {args.controller}\n")
        for reason in res["meta"]["controller_fallbacks"]:
            w(f"  ran on the python controller: {reason}\n")
    w(f"elapsed {res['meta']['elapsed_s']:.0f} s\n")
    return 0


def robustness_lines(rb: dict[str, Any]) -> list[str]:
    """The robustness matrix of ``results.json`` (key ``robustness``) as printed by
    ``vsme reproduce``: one line per cell (distance population, temperature, VCM gain
    factor), the failures of both controllers on the same seeks with 95 %
    Clopper-Pearson intervals and the exact one-sided McNemar p of the VSME being
    worse, then the worst cell of each controller."""

    def col(e: dict[str, Any], n: int) -> str:
        lo, hi = e["ci95"]
        return f"{e['failures']:>5}/{n} [{100 * lo:.2f}, {100 * hi:.2f}] %"

    out = [f"robustness matrix ({rb['seeks_per_cell']} seeks a cell, the same seeks for both controllers; "
           f"results.json robustness): {rb['criterion']}",
           f"  {'cell':34s} {'conventional':>26s} {'vsme':>26s} {'p vsme worse':>12s}  passes"]
    for c in rb["cells"]:
        out.append(f"  {c['label']:34s} {col(c['conventional'], c['seeks']):>26s} {col(c['vsme'], c['seeks']):>26s} "
                   f"{c['p_vsme_worse']:>12.3g}  {'yes' if c['passes'] else 'no'}")
    for who, key in (("VSME", "worst"), ("conventional", "worst_conventional")):
        b = rb[key]
        out.append(f"  worst {who} cell: {b['label']}: VSME {b['vsme']['failures']} of {b['seeks']}, conventional "
                   f"{b['conventional']['failures']}")
    out.append(f"  every cell passes: {'yes' if rb['all_pass'] else 'no'}")
    return out
