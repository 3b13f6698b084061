"""Instructions and cycles per controller step, counted by the CPU on the timed loop only.

Time per step moves with the machine's load; the number of instructions a run retires
does not. This script runs each measurement in its own process under ``perf stat``
(Linux ``perf``, hardware counters) with counting switched on only around the timed
calls (``perf stat -D -1 --control``: the child enables the counters after its kernels
are loaded and warmed, and disables them before it prints), and divides the counts by
the steps run:

- ``lanes`` and ``scalar``: the engines as a user calls them,
  :func:`vsme.simulate.seeks.simulate_seeks` on a batch of the benchmark's seek (8
  tracks, 10 ms) on one thread, each engine's kernel as numba's cache holds it;
- with ``--ablation``: the seek loop with one part removed at a time, the variants of
  ``benchmarks/lane_ablation.py`` compiled into the lane engine's block (or, with
  ``--one-lane``, the scalar engine's); the difference to ``full`` is that part's share
  of the instructions (the variants' results are not meaningful: they only count).

::

    python benchmarks/instructions.py [--seeks 2048] [--rounds 2] [--repeats 3] [--ablation] [--one-lane]

The instruction counts repeat to 0.1 per step from run to run; the cycles are printed as the
median and range of ``--repeats`` processes. ``--events`` counts more of the core's events
per step (the names ``perf list`` gives, e.g. on AMD Zen
``de_dis_cops_from_decoder.disp_op_type.any_fp_dispatch``, the floating-point operations
dispatched); a run whose counters perf had to multiplex (more events than the core has
counters: the counts would be estimates) is refused. A machine without ``perf`` or without
access to its counters (``perf_event_paranoid``) exits with status 2 and says so. With
``--ablation`` a run takes minutes: each process compiles its variant.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import NoReturn

#: CSV event names perf prints (``-x,``), in the order they are asked for
EVENTS = ("instructions", "cycles")


def _child(what: str, seeks: int, rounds: int, one_lane: bool) -> None:
    """Run ``what`` ``rounds`` times with the counters on; print the CPU seconds and steps."""
    import numba
    import numpy as np

    numba.set_num_threads(1)
    if what.startswith("variant:"):
        sys.path.insert(0, str(Path(__file__).parent))
        from lane_ablation import build

        kernels, args, steps = build(one_lane, seeks, [what.split(":", 1)[1]])
        k = next(iter(kernels.values()))

        def run() -> None:
            k(*args)
    else:
        from vsme.simulate.seeks import simulate_seeks
        from vsme.simulate.spec import SeekSpec
        from vsme.simulate.system import SeekSystem

        sysm = SeekSystem.from_config()
        spec = SeekSpec.uniform(8.0, seeks, duration_s=0.01)
        steps = int(np.ceil(0.01 / sysm.design.model.Ts - 1e-9)) * sysm.design.model.r
        simulate_seeks(SeekSpec.uniform(8.0, 64, duration_s=0.01), sysm, seed=0, engine=what)

        def run() -> None:
            simulate_seeks(spec, sysm, seed=0, engine=what)
    ctl, ack = os.environ.get("VSME_PERF_CTL"), os.environ.get("VSME_PERF_ACK")
    if ctl is None or ack is None:
        raise SystemExit("instructions: --child runs under the parent's perf stat only")
    with open(ctl, "w") as fc, open(ack) as fa:
        fc.write("enable\n")
        fc.flush()
        fa.readline()
        c0 = time.process_time()
        for _ in range(rounds):
            run()
        cpu = time.process_time() - c0
        fc.write("disable\n")
        fc.flush()
        fa.readline()
    print(json.dumps({"cpu_s": cpu, "steps": seeks * steps * rounds}))


def _fail(msg: str) -> NoReturn:
    """One line on stderr, exit status 2 (a refusal, not a crash)."""
    print(f"instructions: {msg}", file=sys.stderr)
    raise SystemExit(2)


def _counted(what: str, a: argparse.Namespace) -> dict[str, float]:
    """One child process under ``perf stat``: its counts per step (``instructions``, ``cycles`` and
    the ``--events`` asked for)."""
    events = EVENTS + tuple(a.events)
    with tempfile.TemporaryDirectory() as d:
        ctl, ack = Path(d, "ctl"), Path(d, "ack")
        os.mkfifo(ctl)
        os.mkfifo(ack)
        fd_ctl, fd_ack = os.open(ctl, os.O_RDWR), os.open(ack, os.O_RDWR)
        try:
            cmd = ["perf", "stat", "-D", "-1", "--control", f"fd:{fd_ctl},{fd_ack}", "-x,", "-e", ",".join(events),
                   sys.executable, __file__, "--child", what, "--seeks", str(a.seeks), "--rounds", str(a.rounds)]
            if a.one_lane:
                cmd.append("--one-lane")
            env = dict(os.environ, VSME_PERF_CTL=str(ctl), VSME_PERF_ACK=str(ack))
            p = subprocess.run(cmd, pass_fds=(fd_ctl, fd_ack), env=env, capture_output=True, text=True, check=False)
        finally:
            os.close(fd_ctl)
            os.close(fd_ack)
    if p.returncode != 0:
        _fail(f"{what} failed: {(p.stderr.strip().splitlines() or ['?'])[-1]}")
    counts = {}
    for line in p.stderr.splitlines():
        f = line.split(",")
        if len(f) > 2 and f[2] in events:
            if not f[0].replace(".", "").isdigit():
                if f[0] == "<not supported>":  # no such counter here (a kernel or VM without hardware events)
                    _fail(f"perf cannot count {f[2]} on this machine (<not supported>): `perf list` shows the "
                          "events its kernel has")
                _fail(f"perf could not count {f[2]} ({f[0]}); see /proc/sys/kernel/perf_event_paranoid")
            if len(f) > 4 and f[4] and float(f[4]) < 100.0:
                _fail(f"perf counted {f[2]} {float(f[4]):.0f} % of the time only (more events than the core has "
                      "counters, multiplexed): ask for fewer --events")
            counts[f[2]] = float(f[0])
    res = json.loads(p.stdout.strip().splitlines()[-1])
    missing = [e for e in events if e not in counts]
    if missing:
        _fail(f"perf printed no count of {', '.join(missing)}")
    return {e: counts[e] / res["steps"] for e in events} | {"cpu_ns": res["cpu_s"] / res["steps"] * 1e9}


def _row(label: str, runs: list[dict[str, float]]) -> str:
    ins = [r["instructions"] for r in runs]
    cyc = [r["cycles"] for r in runs]
    ns = [r["cpu_ns"] for r in runs]
    return (f"{label:<26} {statistics.median(ins):>8.1f} {max(ins) - min(ins):>6.1f} "
            f"{statistics.median(cyc):>7.1f} ({min(cyc):.1f}-{max(cyc):.1f}) {statistics.median(ns):>7.1f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeks", type=int, default=2048, help="seeks per call (default 2048)")
    ap.add_argument("--rounds", type=int, default=2, help="calls counted per process (default 2)")
    ap.add_argument("--repeats", type=int, default=3, help="processes per row (default 3)")
    ap.add_argument("--ablation", action="store_true", help="the seek loop with one part removed at a time")
    ap.add_argument("--one-lane", action="store_true", help="with --ablation: the scalar engine's block")
    ap.add_argument("--events", default="", help="more perf events to count per step, comma-separated "
                    "(the names `perf list` gives)")
    ap.add_argument("--child", help=argparse.SUPPRESS)
    a = ap.parse_args()
    for key in ("seeks", "rounds", "repeats"):
        if getattr(a, key) < 1:
            ap.exit(2, f"instructions: --{key} must be at least 1, got {getattr(a, key)}\n")
    a.events = [e for e in a.events.split(",") if e]
    if a.child:
        _child(a.child, a.seeks, a.rounds, a.one_lane)
        return
    if shutil.which("perf") is None:
        ap.exit(2, "instructions: needs Linux perf (perf stat) on the PATH\n")
    if a.ablation:
        sys.path.insert(0, str(Path(__file__).parent))
        from lane_ablation import VARIANTS

        whats = {name: f"variant:{name}" for name in VARIANTS}
        title = f"seek loop in the {'scalar' if a.one_lane else 'lane'} engine's block, one part removed"
    else:
        whats = {"lanes": "lanes", "scalar": "scalar"}
        title = "the engines through simulate_seeks"
    for what in whats.values():  # numba compiles or loads each kernel once before anything is counted
        _counted(what, argparse.Namespace(seeks=16, rounds=1, one_lane=a.one_lane, events=[]))
    runs: dict[str, list[dict[str, float]]] = {name: [] for name in whats}
    for _ in range(a.repeats):  # alternating, so that a change of load falls on every row alike
        for name, what in whats.items():
            runs[name].append(_counted(what, a))
    print(f"{title}: {a.seeks} seeks x {a.rounds} calls, one thread, {a.repeats} processes per row")
    print(f"{'per controller step':<26} {'instr':>8} {'range':>6} {'cycles, median (range)':>22} {'CPU ns':>7}")
    for name, r in runs.items():
        print(_row(name, r))
    for e in a.events:
        medians = (f"{name} {statistics.median(x[e] for x in r):.2f}" for name, r in runs.items())
        print(f"{e} per step: " + ", ".join(medians))
    if a.ablation:
        full = statistics.median(r["instructions"] for r in runs["full"])
        print("instructions each part takes: " + ", ".join(
            f"{name} {full - statistics.median(r['instructions'] for r in runs[name]):.1f}"
            for name in runs if name != "full"))


if __name__ == "__main__":
    main()
