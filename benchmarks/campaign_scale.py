"""Campaign scale benchmark: seeks per second for 1 and 2 workers, peak memory vs N,
on the scalar engine (before) and the lane engine (after), in one run.

Each case runs ``vsme campaign`` as a child process (exactly what a user runs) on a
fresh directory, with ``VSME_ENGINE`` set to the engine, and samples the resident
memory of its whole process tree (the campaign process, whose local workers are its
threads, and anything it starts) every 50 ms with psutil; without psutil it falls back to ``getrusage(RUSAGE_CHILDREN)``
(largest single process only). Throughput is the campaign's own ``seeks_per_s`` of the
session: seeks computed over the wall time of the computation, worker start-up
included; ``seeks_per_cpu_s`` divides the seeks by the CPU time of the whole process
tree (start-up, summary and all), which time shared with other work on the machine
does not inflate. The engines alternate case by case, so both see the same machine; the two
tables of one case must be identical (their off-track probabilities are printed).

Usage::

    python benchmarks/campaign_scale.py                      # 1e4, 1e5 (1 and 2 workers), 1e6 (2 workers)
    python benchmarks/campaign_scale.py --sizes 1e4 1e5 --workers 1 2 --engines lanes
    python benchmarks/campaign_scale.py --config my.toml --chunk-size 20000

The default population is the preset's: the paper's random-seek experiment at the
special temperature (distances uniform over the 70000-track stroke, about 16 ms of
simulated time per seek).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any


def _tree_rss(proc: Any) -> tuple[int, int]:
    """(RSS of the process, RSS of the process and all its descendants), bytes."""
    import psutil

    try:
        main = proc.memory_info().rss
        total = main
        for c in proc.children(recursive=True):
            try:
                total += c.memory_info().rss
            except psutil.Error:
                pass
        return main, total
    except psutil.Error:
        return 0, 0


def _table_digest(out: Path) -> str:
    """SHA-256 of every column of the campaign table, chunk after chunk (the results
    themselves, not the Parquet bytes)."""
    import pyarrow.parquet as pq

    h = hashlib.sha256()
    for f in sorted((out / "chunks").glob("*.parquet")):
        t = pq.read_table(f)
        for name in sorted(t.column_names):
            h.update(name.encode())
            h.update(t.column(name).to_numpy().tobytes())
    return h.hexdigest()


def run_case(n: int, workers: int, chunk: int | None, config: str | None, keep: Path | None = None,
             engine: str = "auto") -> dict[str, Any]:
    """Run one campaign on ``engine``; returns its size, workers, wall time, seeks/s and peak memory."""
    out = Path(tempfile.mkdtemp(prefix="vsme-bench-")) / "c"
    cmd = [sys.executable, "-m", "vsme", "campaign"] + ([config] if config else []) + [
        "--seeks", str(n), "--seed", "1", "--out", str(out), "--workers", str(workers), "--quiet"] + (
        ["--chunk-size", str(chunk)] if chunk else [])
    t0 = time.perf_counter()
    ru0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    peak_main = peak_total = 0
    try:
        import psutil
    except ImportError:
        psutil = None
    env = dict(os.environ, VSME_ENGINE=engine)
    p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=env)
    if psutil is not None:
        ps = psutil.Process(p.pid)
        while p.poll() is None:
            m, t = _tree_rss(ps)
            peak_main, peak_total = max(peak_main, m), max(peak_total, t)
            time.sleep(0.05)
    _, err = p.communicate()
    wall = time.perf_counter() - t0
    ru1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (ru1.ru_utime + ru1.ru_stime) - (ru0.ru_utime + ru0.ru_stime)
    if p.returncode != 0:
        raise RuntimeError(f"campaign failed ({p.returncode}): {err.strip()}")
    if psutil is None:
        peak_total = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss * 1024
    s = json.loads((out / "summary.json").read_text())
    sess = s["throughput"]["last_session"]
    chunk_used = json.loads((out / "manifest.json").read_text())["chunk_size"]
    row = {
        "seeks": n,
        "workers": workers,
        "engine": engine,
        "chunk_size": chunk_used,
        "table_sha256": _table_digest(out),
        "wall_s": wall,
        "compute_s": sess["wall_s"],
        "seeks_per_s": sess["seeks_per_s"],
        "cpu_s": cpu,
        "seeks_per_cpu_s": n / cpu if cpu > 0 else None,
        "peak_rss_main_mb": peak_main / 2**20,
        "peak_rss_total_mb": peak_total / 2**20,
        "off_track": s["off_track"]["probability"],
        "disk_mb": sum(f.stat().st_size for f in (out / "chunks").iterdir()) / 2**20,
    }
    if keep is None:
        shutil.rmtree(out.parent, ignore_errors=True)
    return row


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", nargs="+", type=float, default=[1e4, 1e5], help="N for 1 and 2 workers")
    ap.add_argument("--workers", nargs="+", type=int, default=[1, 2])
    ap.add_argument("--large", type=float, default=1e6, help="one more N, with the largest worker count (0: skip)")
    ap.add_argument("--chunk-size", type=int, default=None, help="default: the campaign's (N/16 within 256..10000)")
    ap.add_argument("--config", default=None, help="TOML configuration (default: the preset population)")
    ap.add_argument("--engines", nargs="+", default=["scalar", "lanes"], choices=["scalar", "lanes", "auto"],
                    help="engines to time, each case on each (default: scalar lanes)")
    ap.add_argument("--json", default=None, help="also write the rows to this file")
    a = ap.parse_args(argv)
    cases = [(int(n), w) for n in a.sizes for w in a.workers]
    if a.large:
        cases.append((int(a.large), max(a.workers)))
    print(f"# vsme campaign scale, {os.cpu_count()} CPUs, config {a.config or '<preset>'}, "
          f"load average before {os.getloadavg()[0]:.2f}")
    print(f"{'seeks':>9} {'workers':>7} {'engine':>7} {'chunk':>6} {'wall s':>8} {'seeks/s':>9} {'CPU s':>7} "
          f"{'seeks/CPU s':>11} {'peak RSS main MB':>17} {'peak RSS tree MB':>17} {'disk MB':>8} {'off-track':>9}")
    rows = []
    for n, w in cases:
        per = {}
        for eng in a.engines:
            r = run_case(n, w, a.chunk_size, a.config, engine=eng)
            rows.append(r)
            per[eng] = r
            print(
                f"{n:>9} {w:>7} {eng:>7} {r['chunk_size']:>6} {r['wall_s']:>8.1f} {r['seeks_per_s']:>9.0f} "
                f"{r['cpu_s']:>7.1f} {r['seeks_per_cpu_s']:>11.0f} {r['peak_rss_main_mb']:>17.0f} "
                f"{r['peak_rss_total_mb']:>17.0f} {r['disk_mb']:>8.1f} "
                f"{r['off_track']:>9.5f}",
                flush=True,
            )
        if "scalar" in per and "lanes" in per:
            same = per["lanes"]["table_sha256"] == per["scalar"]["table_sha256"]
            print(f"{'':>9} {'':>7} lanes/scalar seeks per second: "
                  f"{per['lanes']['seeks_per_s'] / per['scalar']['seeks_per_s']:.2f}x, tables "
                  f"{'identical' if same else 'DIFFERENT'}", flush=True)
    if a.json:
        Path(a.json).write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
