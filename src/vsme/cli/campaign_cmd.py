"""``vsme campaign`` and ``vsme tune``: Monte-Carlo campaigns and automatic tuning.

::

    vsme campaign [CONFIG] --seeks N --out DIR [--seed S] [--workers N | --scheduler ADDRESS
                  [--scheduler-timeout SECONDS]] [--resume] [--chunk-size M] [--quiet]
    vsme campaign --verify DIR
    vsme tune [CONFIG] --budget SEEKS --out DIR [--seed S] [--validation-seeks V]
              [--workers N | --scheduler ADDRESS [--scheduler-timeout SECONDS]] [--quiet]

Without CONFIG the population is the paper's random-seek experiment at the special
temperature (see ``vsme config``, section ``[population]``). ``--verify DIR`` checks
a finished campaign (every chunk against its SHA-256 checksum and the manifest, the
summary against the chunks) without running anything: exit 0 when intact, 2 with
one line saying what is wrong.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

__all__ = ["register"]


def _integer(text: str) -> int:
    """argparse type: an integer, also written like ``1e6``."""
    try:
        return int(text)
    except ValueError:
        f = float(text)  # ValueError again: argparse reports "invalid integer value"
        if not f.is_integer():
            raise ValueError(text) from None
        return int(f)


_integer.__name__ = "integer"


def _common(p: argparse.ArgumentParser, out_required: bool = True) -> None:
    from ..campaign.backend import DEFAULT_SCHEDULER_TIMEOUT, MAX_WORKERS

    p.add_argument("config", nargs="?", help="TOML configuration (default: built-in preset)")
    p.add_argument("--out", required=out_required, metavar="DIR", help="output directory")
    p.add_argument("--seed", type=_integer, default=None, help="seed of every random number (default 0)")
    g = p.add_argument_group("where the seeks run (default: one local worker per CPU)")
    g.add_argument("--workers", type=_integer, default=None, metavar="N",
                   help=f"local workers: numba threads of this process (at most {MAX_WORKERS})")
    g.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run on an existing Dask distributed cluster, e.g. tcp://127.0.0.1:8786")
    g.add_argument("--scheduler-timeout", type=float, default=DEFAULT_SCHEDULER_TIMEOUT, metavar="SECONDS",
                   help=f"give up reaching the scheduler after this long (default {DEFAULT_SCHEDULER_TIMEOUT:g} s)")
    p.add_argument("--quiet", action="store_true", help="no progress (bar on a terminal, lines in a log)")
    p.add_argument("--allow-unstable", action="store_true",
                   help="run even if the drive loop is unstable at a gain factor of [design_population] "
                        "gain_factor or of the seeks run (see vsme design)")


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``campaign`` and ``tune`` parsers."""
    c = sub.add_parser("campaign", help="resumable Monte-Carlo seek campaign (Parquet chunks, summary)",
                       description="Simulate N seeks of the configured population, chunk by chunk; each chunk is one "
                                   "Parquet file in DIR/chunks; DIR/summary.json and summary.html at the end.")
    _common(c, out_required=False)
    c.add_argument("--seeks", type=_integer, default=None, metavar="N", help="number of seeks (ids 0..N-1)")
    c.add_argument(
        "--resume",
        action="store_true",
        help="continue the campaign in DIR, or start it if DIR holds none (refused if the config or seed differ)",
    )
    c.add_argument("--chunk-size", type=_integer, default=None, metavar="M",
                   help="seeks per chunk (default: N/16 within 256..10000; on resume the campaign's own)")
    c.add_argument("--controller", default="python", metavar="KIND",
                   help="controller in the loop: python (default), c-double, c-float or c-fixed (the generated C)")
    c.add_argument("--verify", default=None, metavar="DIR",
                   help="check the finished campaign in DIR (checksums, manifest, summary) without running anything")
    c.set_defaults(handler=run_campaign_cmd)

    t = sub.add_parser("tune", help="search gamma, delta and the low-pass cut-off (successive halving)",
                       description="Search the discontinuous term's parameters on the configured population with "
                                   "common random numbers and successive halving; validate the best and the "
                                   "reproduce settings on fresh seeks. Writes DIR/tune.json and DIR/tune.md.")
    _common(t)
    t.add_argument("--budget", type=_integer, required=True, metavar="SEEKS",
                   help="total seeks, validation included")
    t.add_argument("--validation-seeks", type=_integer, default=None, metavar="V",
                   help="fresh seeks for each validated setting (default budget/5)")
    t.set_defaults(handler=run_tune_cmd)


def _check(args: argparse.Namespace) -> None:
    from .._errors import ParameterError
    from .._validate import as_float, as_int
    from ..campaign.backend import MAX_SCHEDULER_TIMEOUT, MAX_WORKERS, check_scheduler_address
    from ..campaign.manifest import MAX_SEED

    if args.workers is not None and args.scheduler is not None:
        raise ParameterError("--workers", "cannot be combined with --scheduler (the cluster decides the workers)")
    if args.workers is not None:
        as_int(args.workers, "--workers", lo=1, hi=MAX_WORKERS)
    args.seed = 0 if args.seed is None else as_int(args.seed, "--seed", lo=0, hi=MAX_SEED)
    as_float(args.scheduler_timeout, "--scheduler-timeout", lo=0.0, lo_open=True, hi=MAX_SCHEDULER_TIMEOUT)
    if args.scheduler is not None:
        check_scheduler_address(args.scheduler)


def _verify(args: argparse.Namespace) -> int:
    from .._errors import ConfigError, ParameterError
    from ..campaign.verify import verify_campaign

    given = [opt for opt, v in (("CONFIG", args.config), ("--out", args.out), ("--seeks", args.seeks),
                                ("--seed", args.seed), ("--resume", args.resume or None),
                                ("--chunk-size", args.chunk_size), ("--workers", args.workers),
                                ("--scheduler", args.scheduler)) if v is not None]
    if given:
        raise ParameterError("--verify", f"checks a finished campaign and runs nothing; it cannot be combined with "
                                         f"{', '.join(given)}")
    v = verify_campaign(args.verify)
    if not v.ok:
        raise ConfigError("--verify", v.describe())
    sys.stdout.write(v.describe() + "\n")
    return 0


def _require_stable(cfg: Any, estimators: list[str], allow: bool) -> None:
    """Refuse a design whose drive loop is unstable at a gain factor of
    ``[design_population] gain_factor`` or of the campaign's ``[population]
    gain_factor`` range (times ``[drive] gain_factor``), unless ``--allow-unstable``."""
    if allow:
        return
    from ..simulate.system import SeekSystem, refuse_unstable

    system = SeekSystem.from_config(cfg)
    g0 = float(system.drive.gain_factor)
    refuse_unstable(system, cfg, estimators,
                    gains=[(g0 * float(g), "[population] gain_factor") for g in cfg.population.gain_factor])


def run_campaign_cmd(args: argparse.Namespace) -> int:
    """Handler of ``vsme campaign`` (and ``vsme campaign --verify DIR``)."""
    from .._errors import ParameterError
    from .._validate import as_int
    from ..campaign.manifest import MAX_CHUNK_SIZE, MAX_SEEKS
    from ..campaign.runner import run_campaign
    from ..config.loader import load_config

    if args.verify is not None:
        return _verify(args)
    if args.seeks is None:
        raise ParameterError("--seeks", "is required: the number of seeks (or --verify DIR to check a campaign)")
    if args.out is None:
        raise ParameterError("--out", "is required: the campaign directory")
    _check(args)
    from ..codegen.spec import CONTROLLERS

    if args.controller not in CONTROLLERS:
        raise ParameterError("--controller", f"must be one of {', '.join(CONTROLLERS)}, got {args.controller[:40]!r}")
    as_int(args.seeks, "--seeks", lo=1, hi=MAX_SEEKS)
    if args.chunk_size is not None:
        as_int(args.chunk_size, "--chunk-size", lo=1, hi=MAX_CHUNK_SIZE)
    cfg = load_config(args.config)
    _require_stable(cfg, [cfg.population.estimator], args.allow_unstable)
    res = run_campaign(cfg, seeks=args.seeks, seed=args.seed, out=args.out, workers=args.workers,
                       scheduler=args.scheduler, resume=args.resume, chunk_size=args.chunk_size,
                       progress=not args.quiet, scheduler_timeout=args.scheduler_timeout, controller=args.controller)
    s = res.summary
    o = s["off_track"]
    st = s["settle_time_s"]
    tp = s["throughput"]["last_session"]
    ms = lambda x: "not settled" if x is None else f"{1e3 * x:.3f} ms"  # noqa: E731
    sps = tp.get("seeks_per_s")
    lines = [
        f"campaign {res.out}: {s['seeks']} seeks ({res.chunks_computed} chunks computed, {res.chunks_reused} reused "
        "and verified" + (f", {len(res.rejected)} failing verification recomputed" if res.rejected else "") + ")",
        f"off-track probability {100 * o['probability']:.4g} %  95 % CI [{100 * o['ci95'][0]:.4g}, "
        f"{100 * o['ci95'][1]:.4g}] %"
        f"  ({o['failures']}/{o['seeks']})",
        f"settle time p50 {ms(st['p50'])}  p99 {ms(st['p99'])}  p99.9 {ms(st['p99.9'])}  not settled "
        f"{st['not_settled']}",
        f"engine status (the +-{s['seek_test']['settle_window_tracks']:g} track settle window; the off-track test is "
        f"the line above): settled {s['status']['ok']}  settled after the DAC clipped {s['status']['saturated']}  "
        f"diverged {s['status']['diverged']}  unsettled {s['status']['unsettled']}",
        f"throughput {sps:.0f} seeks/s this session" if sps else "throughput: nothing computed this session",
        f"summary: {res.out / 'summary.json'}, {res.out / 'summary.html'} and the figures "
        + ", ".join(f["file"] for f in s["figures"]),
    ]
    sys.stdout.write("\n".join(lines) + "\n")
    return 0


def run_tune_cmd(args: argparse.Namespace) -> int:
    """Handler of ``vsme tune``."""
    from .._paths import output_dir
    from .._validate import as_int
    from ..campaign.tune import MAX_TUNE_BUDGET, render_report, tune
    from ..config.loader import load_config

    _check(args)
    as_int(args.budget, "--budget", lo=1, hi=MAX_TUNE_BUDGET)
    if args.validation_seeks is not None:
        as_int(args.validation_seeks, "--validation-seeks", lo=1, hi=MAX_TUNE_BUDGET)
    output_dir(args.out, "--out", create=False)
    cfg = load_config(args.config)
    _require_stable(cfg, ["vsme"], args.allow_unstable)
    res = tune(cfg, budget=args.budget, seed=args.seed, out=args.out, validation_seeks=args.validation_seeks,
               workers=args.workers, scheduler=args.scheduler, progress=not args.quiet,
               scheduler_timeout=args.scheduler_timeout)
    sys.stdout.write(render_report(res.report))
    out = Path(args.out)
    sys.stdout.write(f"written: {out / 'tune.json'}, {out / 'tune.md'}\n")
    return 0
