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


def _instructions(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    """``benchmarks/instructions.py ARGS`` in a subprocess, its output captured."""
    return subprocess.run([sys.executable, str(BENCH / "instructions.py"), *args], capture_output=True, text=True,
                          env=env, check=False)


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
    p = _instructions(opt, "0")
    assert p.returncode == 2
    assert p.stderr.strip().splitlines() == [f"instructions: {opt} must be at least 1, got 0"]


def test_instructions_without_perf_says_so_in_one_line(tmp_path: Path) -> None:
    env = dict(os.environ, PATH=str(tmp_path))  # an empty directory: no perf on it
    p = _instructions(env=env)
    assert p.returncode == 2
    assert p.stderr.strip().splitlines() == ["instructions: needs Linux perf (perf stat) on the PATH"]


def _fake_perf(tmp_path: Path, stderr_lines: list[str]) -> dict[str, str]:
    """A ``perf`` on the PATH that prints ``stderr_lines`` as perf stat's CSV and a child's result."""
    script = tmp_path / "perf"
    body = "".join(f"print({line!r}, file=sys.stderr)\n" for line in stderr_lines)
    script.write_text(f"#!{sys.executable}\nimport sys\n{body}print('{{\"cpu_s\": 1.0, \"steps\": 100}}')\n")
    script.chmod(0o755)
    return dict(os.environ, PATH=f"{tmp_path}{os.pathsep}{os.environ.get('PATH', '')}")


def test_instructions_refuses_multiplexed_counts(tmp_path: Path) -> None:
    # perf stat -x, fields: value, unit, event, run time, percent of the time counted
    env = _fake_perf(tmp_path, ["5000,,instructions,1000,40.00,,", "3000,,cycles,1000,40.00,,"])
    p = _instructions(env=env)
    assert p.returncode == 2
    assert p.stderr.strip().splitlines() == [
        "instructions: perf counted instructions 40 % of the time only (more events than the core has counters, "
        "multiplexed): ask for fewer --events"]


def test_instructions_names_an_event_perf_cannot_count(tmp_path: Path) -> None:
    env = _fake_perf(tmp_path, ["5000,,instructions,1000,100.00,,", "3000,,cycles,1000,100.00,,",
                                "<not supported>,,no_such_event,0,100.00,,"])
    p = _instructions("--events", "no_such_event", env=env)
    # the warm-up counts instructions and cycles only; the first counted row asks for the event
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert lines == ["instructions: perf cannot count no_such_event on this machine (<not supported>): `perf list` "
                     "shows the events its kernel has"]


def test_instructions_points_at_the_paranoia_setting_when_a_count_is_refused(tmp_path: Path) -> None:
    env = _fake_perf(tmp_path, ["<not counted>,,instructions,0,0.00,,", "3000,,cycles,1000,100.00,,"])
    p = _instructions(env=env)
    assert p.returncode == 2
    assert p.stderr.strip().splitlines() == [
        "instructions: perf could not count instructions (<not counted>); see /proc/sys/kernel/perf_event_paranoid"]


def test_instructions_says_when_perf_printed_no_count(tmp_path: Path) -> None:
    env = _fake_perf(tmp_path, ["5000,,instructions,1000,100.00,,"])
    p = _instructions(env=env)
    assert p.returncode == 2
    assert p.stderr.strip().splitlines() == ["instructions: perf printed no count of cycles"]


def _campaign_ab(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, str(BENCH / "campaign_ab.py"), *args], capture_output=True, text=True,
                          check=False)


@pytest.mark.parametrize(("args", "line"), [
    (["--seeks", "999"], "campaign_ab: --seeks must be at least 1000, got 999"),
    (["--rounds", "0"], "campaign_ab: --rounds must be at least 1, got 0"),
])
def test_campaign_ab_refuses_a_bad_count_naming_the_option(args: list[str], line: str) -> None:
    root = str(BENCH.parent)
    p = _campaign_ab(root, root, *args)
    assert p.returncode == 2
    assert p.stderr.strip().splitlines() == [line]


def test_campaign_ab_refuses_a_directory_that_is_not_a_source_tree(tmp_path: Path) -> None:
    p = _campaign_ab(str(tmp_path), str(BENCH.parent))
    assert p.returncode == 2
    assert p.stderr.strip().splitlines() == [
        f"campaign_ab: first: {tmp_path} is not a vsme source tree (no src/vsme/__init__.py)"]
