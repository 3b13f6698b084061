"""``vsme bench``: the standard performance workload."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

__all__ = ["register", "run", "MAX_BENCH_SEEKS", "MAX_REPEATS"]

#: Most ``--seeks`` of the benchmark (its result rows and per-seek inputs are held
#: in memory: about 0.2 KB per seek; 10**6 seeks take about 30 s per repeat of the
#: scalar engine here).
MAX_BENCH_SEEKS = 10**6
#: Most ``--repeats``.
MAX_REPEATS = 100


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench", help="benchmark the lane and the scalar engine, their roofline, and python-control")
    p.add_argument(
        "--seeks", type=int, default=10_000, help=f"number of seeks (default 10000, at most {MAX_BENCH_SEEKS})"
    )
    p.add_argument(
        "--repeats", type=int, default=3, help=f"timed repeats, best kept (default 3, at most {MAX_REPEATS})"
    )
    p.add_argument(
        "--campaign-seeks", type=int, default=None, metavar="N",
        help="seeks of the campaign stage: the bench's seek as a campaign on 2 workers, chunks in a temporary "
             "directory (default 1000000; 0: no campaign stage)",
    )
    p.add_argument("--no-asm", action="store_true", help="skip counting the lane kernel's packed instructions "
                                                         "(a fresh compile of a few seconds)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    p.set_defaults(handler=run)


class _Stages:
    """``run_bench``'s progress callback on a :class:`vsme._progress.Progress`: each stage
    named as it starts (a line at once, and at least every few seconds off a terminal),
    the stages counted as they end."""

    def __init__(self, progress: Any) -> None:
        self.progress, self.started = progress, False

    def __call__(self, stage: str) -> None:
        """Start ``stage``."""
        if self.started:
            self.progress.update(1)
        self.started = True
        self.progress.stage(stage)
        self.progress.tick(force=True)


def run(args: argparse.Namespace) -> int:
    from .._validate import as_int
    from ..campaign.bench import DEFAULT_CAMPAIGN_SEEKS, EFFICIENCY_TARGET, campaign_bench, check_campaign_seeks
    from ..simulate.bench import run_bench

    as_int(args.seeks, "--seeks", lo=1, hi=MAX_BENCH_SEEKS)
    as_int(args.repeats, "--repeats", lo=1, hi=MAX_REPEATS)
    campaign_seeks = check_campaign_seeks(DEFAULT_CAMPAIGN_SEEKS if args.campaign_seeks is None
                                          else args.campaign_seeks)
    from .._jit import kernels_cached
    from .._progress import Progress, announce_compilation

    with Progress("bench", unit="stage", quiet=args.quiet) as progress:
        announce_compilation(progress, kernels_cached())
        stages = _Stages(progress)
        out = run_bench(n_seeks=args.seeks, repeats=args.repeats, asm=not args.no_asm, progress=stages)
        if campaign_seeks:
            out.update(campaign_bench(campaign_seeks, repeats=args.repeats, progress=stages))
            out["targets"]["campaign_efficiency_min"] = EFFICIENCY_TARGET
            out["meets_targets"] = bool(out["meets_targets"] and out["campaign_meets_target"])
    if args.json:
        sys.stdout.write(json.dumps(out) + "\n")
        return 0
    sys.stdout.write("\n".join(_lines(out)) + "\n")
    return 0


def _lines(out: dict[str, Any]) -> list[str]:
    """The human-readable report of :func:`vsme.simulate.bench.run_bench`."""
    w = out["workload"]
    ops = out["ops_per_step"]
    peak = out["peak_gflops_per_core"]
    tg = out["targets"]
    lines = [
        f"workload: {w['seeks']} seeks x {w['distance_tracks']:g} tracks x {w['duration_s'] * 1e3:g} ms at "
        f"{w['control_rate_hz'] / 1e3:g} kHz ({w['steps_per_seek']} steps/seek), {out['cores']} cores",
        f"  {'engine':<8} {'wall s':>7} {'ns/step/core':>13} {'CPU ns/step':>12} {'GFLOP/s/core':>13} {'of peak':>8}",
    ]
    for name, pre in (("lanes", ""), ("scalar", "scalar_")):
        lines.append(f"  {name:<8} {out[pre + 'engine_wall_s']:>7.3f} {out[pre + 'ns_per_step']:>13.1f} "
                     f"{out[pre + 'cpu_ns_per_step']:>12.1f} {out[pre + 'gflops_per_core']:>13.2f} "
                     f"{out[pre + 'fraction_of_peak']:>8.1%}")
    t = ops["total"]
    lines += [
        f"  lanes {out['speedup']:.2f}x faster than scalar ({out['lanes']} seeks per block); metrics identical: "
        f"{'yes' if out['engines_identical'] else 'NO'}",
        f"  roofline: {out['flops_per_step']:.1f} flops/step (" + ", ".join(
            f"{k} {v['flops']:.1f}" for k, v in ops["sections"].items()) + f"), {t['divisions']:.2f} divisions, "
        f"{t['other']:.1f} other operations",
        f"            peak {peak:.1f} GFLOP/s/core with FMA, {out['peak_mul_add_gflops_per_core']:.1f} as "
        f"multiply + add; divisions {out['divisions_ns_per_step']:.1f} ns/step",
        f"            floors per step: flops {out['flop_floor_ns_per_step']:.1f} ns, every lane operation "
        f"{out['op_floor_ns_per_step']:.1f} ns (divisions {out['division_floor_ns_per_step']:.1f} of it), "
        f"against {out['cpu_ns_per_step']:.1f} CPU ns measured",
        f"            noise generator {out['rng_ns_per_step']:.2f} ns/step drawn for a block of lanes at once, "
        f"{out['scalar_rng_ns_per_step']:.2f} ns/step one seek at a time",
    ]
    asm = out["lane_kernel_asm"]
    if asm is not None:
        lines.append(
            f"  lane kernel: {asm['packed_zmm']} zmm + {asm['packed_ymm']} ymm + {asm['packed_xmm']} xmm packed, "
            f"{asm['scalar']} scalar double ops ({asm['packed_fraction']:.0%} packed), {asm['fma']} FMA"
        )
    lines += [
        f"  python-control     {out['python_control_s_per_seek']:.3f} s per seek, update function in Python  ->  "
        "engine "
        f"{out['python_control_ratio']:.0f}x faster (target >= 500)",
        f"                     {out['python_control_compiled_kernels_s_per_seek']:.4f} s per seek, update function "
        "calling the "
        f"compiled kernels  ->  {out['python_control_compiled_kernels_ratio']:.0f}x",
        f"  same loop check    final position {out['engine_final_position_tracks']:.5f} (engine) vs "
        f"{out['python_control_final_position_tracks']:.5f} / "
        f"{out['python_control_compiled_kernels_final_position_tracks']:.5f} "
        f"(python-control) tracks",
        f"  generated C        {out['c_double_ns_per_step']:.1f} ns per step (c-double), "
        f"{out['c_fixed_ns_per_step']:.1f} ns (c-fixed), same workload",
        *(
            f"  {p:<18} {o['multiplies']:.1f} multiplies, {o['adds']:.1f} adds, {o['divides']:.2f} divides per step"
            for p, o in out["operations_per_step"].items()
        ),
        *_campaign_lines(out),
        f"  targets            {'met' if out['meets_targets'] else 'NOT met'}: lane engine "
        f"{out['cpu_ns_per_step']:.1f} CPU ns/step against <= {tg['ns_per_step_max']:.1f} "
        f"({tg['ns_per_step_max_at_reference_peak']:g} on a core of {tg['reference_peak_gflops_per_core']:g} GFLOP/s, "
        f"multiply + add, scaled to this core's measured {out['peak_mul_add_gflops_per_core']:.1f}); "
        f"python-control ratio {out['python_control_ratio']:.0f} against "
        f">= {tg['python_control_ratio_min']:g}"
        + (f"; campaign efficiency {out['campaign_efficiency']:.2f} against >= {tg['campaign_efficiency_min']:g}"
           if "campaign_efficiency" in out else ""),
    ]
    return lines


def _startup_line(out: dict[str, Any]) -> str:
    """The campaign's start-up apart from its steady rate, and a warning if it compiled kernels."""
    first, steady = out.get("campaign_first_chunk_s"), out.get("campaign_steady_seeks_per_s")
    line = "start-up: first chunk on disk after " + ("?" if first is None else f"{first:.2f} s")
    if out.get("campaign_engine_load_s") is not None:
        line += (f" (the engine's one-time load in a fresh process {out['campaign_engine_load_s']:.2f} s, "
                 f"{100 * out['campaign_engine_load_share']:.1f} % of the campaign's window)")
    if steady is not None:
        line += f"; then {steady:.0f} seeks/s"
        if out.get("campaign_steady_path_efficiency") is not None:
            line += f" (the path's {out['campaign_steady_path_efficiency']:.3f} once started)"
    if out.get("campaign_kernels_compiled"):
        line += (f"; WARNING: {out['campaign_kernels_compiled']} kernel(s) compiled inside the campaign "
                 "(numba's cache was cold or stale): its rate times the compiler")
    if out.get("campaign_engine_load_kernels_compiled"):
        line += (f"; WARNING: the load's processes compiled {out['campaign_engine_load_kernels_compiled']} "
                 "kernel(s): the load times the compiler")
    return line


def _campaign_lines(out: dict[str, Any]) -> list[str]:
    """The campaign stage's lines (:func:`vsme.campaign.bench.campaign_bench`), or that it did not run."""
    if "campaign_efficiency" not in out:
        return ["  campaign           not run (--campaign-seeks 0)"]
    w = out["campaign_workload"]
    full, quarter = out["campaign_runs"]["full"], out["campaign_runs"]["quarter"]

    def peak(run: dict[str, Any]) -> float:
        return float(max(run["peak_rss_parent_mb"], run["peak_rss_worker_mb"] or 0.0))

    return [
        f"  campaign           {w['seeks']} seeks of 8 tracks ({w['steps_per_seek']} steps each) on {w['workers']} "
        f"workers, chunks of {w['chunk_size']} on disk: {out['campaign_seeks_per_s']:.0f} seeks/s "
        f"({full['compute_s']:.2f} s, then {full['summary_s']:.2f} s for the summary)",
        f"                     one engine on one thread {out['engine_seeks_per_s']:.0f} seeks/s  ->  efficiency "
        f"{out['campaign_efficiency']:.3f} (target >= {out['campaign_target']['efficiency_min']:g}: "
        f"{'met' if out['campaign_meets_target'] else 'NOT met'}); in CPU time {out['campaign_cpu_efficiency']:.3f}",
        ("                     engines side by side: not measured (numba's threading layer runs one kernel at a time)"
         if out.get("engines_side_by_side_seeks_per_s") is None else
         f"                     {w['workers']} engines side by side {out['engines_side_by_side_seeks_per_s']:.0f} "
         f"seeks/s: the machine's scaling {out['engines_scaling']:.3f} x the campaign path's "
         f"{out['campaign_path_efficiency']:.3f}"),
        "                     " + _startup_line(out),
        f"                     peak RSS {peak(full):.0f} MB at {full['seeks']} seeks, {peak(quarter):.0f} MB at "
        f"{quarter['seeks']} ({out['campaign_rss_growth_mb']:+.1f} MB); verified: "
        f"{'yes' if out['campaign_verified'] else 'NO'}; removed: "
        f"{'yes' if not out['campaign_left_files'] else 'NO, left ' + ', '.join(out['campaign_left_files'])}",
    ]
