"""The benchmark scripts that count and ablate the seek loop still fit the loop they measure."""

from __future__ import annotations

import importlib.util
import inspect
import os
import subprocess
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parent.parent / "benchmarks"


def _load(name: str):
    spec = importlib.util.spec_from_file_location(name, BENCH / f"{name}.py")
    assert spec is not None and spec.loader is not None
    m = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(m)
    return m


def test_every_ablation_edit_finds_its_line_in_the_one_seek_loop() -> None:
    from vsme.simulate import loop

    src = inspect.getsource(loop.seek_loop.py_func)
    variants = _load("lane_ablation").VARIANTS
    assert variants["full"] == []
    for name, edits in variants.items():
        for old, _new in edits:
            assert src.count(old) == 1, (name, old)


@pytest.mark.parametrize("opt", ["--seeks", "--rounds", "--repeats"])
def test_instructions_refuses_a_count_below_one_naming_the_option(opt: str) -> None:
    p = subprocess.run([sys.executable, str(BENCH / "instructions.py"), opt, "0"], capture_output=True, text=True,
                       check=False)
    assert p.returncode == 2
    assert p.stderr.strip().splitlines() == [f"instructions: {opt} must be at least 1, got 0"]


def test_instructions_without_perf_says_so_in_one_line(tmp_path: Path) -> None:
    env = dict(os.environ, PATH=str(tmp_path))  # an empty directory: no perf on it
    p = subprocess.run([sys.executable, str(BENCH / "instructions.py")], capture_output=True, text=True, env=env,
                       check=False)
    assert p.returncode == 2
    assert p.stderr.strip().splitlines() == ["instructions: needs Linux perf (perf stat) on the PATH"]
