"""The bench's campaign on two source trees, alternating: is a change to the campaign path faster?

Each round runs the campaign stage of ``vsme bench`` (:func:`vsme.campaign.bench.run_child`:
the bench's seek as a campaign of ``--seeks`` seeks on 2 local workers, its chunks on
disk in a temporary directory) once per tree, each in a fresh Python process whose
``PYTHONPATH`` is that tree's ``src``, the order swapped every round so that neither
tree always runs first on a machine whose load drifts. A first round per tree is not
counted (it fills numba's cache of that tree). Per round it prints the campaign's
seeks/s, its first chunk on disk and its steady rate; then each tree's medians and, per
round, the ratio of the second tree to the first::

    git worktree add /tmp/old HEAD~1
    python benchmarks/campaign_ab.py /tmp/old . [--seeks 1000000] [--rounds 4]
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
from pathlib import Path
from typing import Any, NoReturn

_CHILD = ("import json, sys; from vsme.campaign.bench import run_child; "
          "print(json.dumps(run_child(int(sys.argv[1]), 2, sys.argv[2])))")


def _fail(msg: str) -> NoReturn:
    """One line on stderr, exit status 2 (a refusal, not a crash)."""
    print(f"campaign_ab: {msg}", file=sys.stderr)
    raise SystemExit(2)


def _tree(arg: str, name: str) -> Path:
    src = Path(arg).resolve() / "src"
    if not (src / "vsme" / "__init__.py").is_file():
        _fail(f"{name}: {arg} is not a vsme source tree (no src/vsme/__init__.py)")
    return src


def _run(src: Path, seeks: int) -> dict[str, Any]:
    d = tempfile.mkdtemp(prefix="vsme-ab-")
    try:
        p = subprocess.run([sys.executable, "-c", _CHILD, str(seeks), str(Path(d) / "c")],
                           env=dict(os.environ, PYTHONPATH=str(src)), capture_output=True, text=True, check=False)
    finally:
        shutil.rmtree(d, ignore_errors=True)
    if p.returncode != 0:
        _fail(f"the campaign of {src.parent} failed: {(p.stderr.strip().splitlines() or ['?'])[-1]}")
    result: dict[str, Any] = json.loads(p.stdout.strip().splitlines()[-1])
    return result


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("first", help="a vsme source tree (e.g. a git worktree of the old commit)")
    ap.add_argument("second", help="another vsme source tree (e.g. this one)")
    ap.add_argument("--seeks", type=int, default=1_000_000, help="seeks per campaign (default 1e6, at least 1000)")
    ap.add_argument("--rounds", type=int, default=4, help="counted rounds (default 4)")
    a = ap.parse_args()
    if a.seeks < 1000:
        _fail(f"--seeks must be at least 1000, got {a.seeks}")
    if a.rounds < 1:
        _fail(f"--rounds must be at least 1, got {a.rounds}")
    trees = [_tree(a.first, "first"), _tree(a.second, "second")]
    runs: dict[Path, list[dict[str, Any]]] = {t: [] for t in trees}
    for r in range(a.rounds + 1):
        for t in trees if r % 2 == 0 else trees[::-1]:
            j = _run(t, a.seeks)
            if r == 0:
                continue
            runs[t].append(j)
            steady = j["steady_seeks_per_s"]
            print(f"round {r} {t.parent}: {j['seeks_per_s']:.0f} seeks/s, first chunk {j['first_chunk_s']:.3f} s, "
                  f"steady {'?' if steady is None else f'{steady:.0f}'} seeks/s, "
                  f"kernels compiled {j['kernels_compiled']}", flush=True)
    for t in trees:
        js = runs[t]
        print(f"{t.parent}: median {statistics.median(j['seeks_per_s'] for j in js):.0f} seeks/s, first chunk "
              f"{statistics.median(j['first_chunk_s'] for j in js):.3f} s")
    ratios = [b["seeks_per_s"] / f["seeks_per_s"] for f, b in zip(runs[trees[0]], runs[trees[1]], strict=True)]
    print("second / first, round by round: " + ", ".join(f"{x:.3f}" for x in ratios))


if __name__ == "__main__":
    main()
