"""``vsme seek`` and ``vsme bench`` command lines."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from vsme.cli.main import main


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "vsme", *args], capture_output=True, text=True, timeout=300)


def test_law_none_on_the_command_line_is_the_configs_law_none(tmp_path, capsys):
    """``--law none`` (the integral observer alone, as ``[vsm] law = "none"`` of
    examples/nss.toml sets it) gives the seek the configuration gives."""
    cfg = tmp_path / "none.toml"
    cfg.write_text('[vsm]\nlaw = "none"\n')
    runs = []
    for argv in (["seek", "--distance", "8", "--law", "none", "--json"],
                 ["seek", str(cfg), "--distance", "8", "--json"]):
        assert main(argv) == 0
        runs.append(json.loads(capsys.readouterr().out))
    assert runs[0]["status"] == "ok"
    assert {k: v for k, v in runs[0].items() if k != "config"} == {k: v for k, v in runs[1].items() if k != "config"}
    assert main(["seek", "--distance", "8", "--law", "eq41", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["rms_estimation_error_tracks"] != runs[0]["rms_estimation_error_tracks"]


@pytest.mark.parametrize("backward", [False, True])
def test_seek_json_both_estimators(backward, capsys):
    # paper Sec. 3.1, Fig. 8: 8-track seeks with the VCM gain -30 %, forward and backward
    out = {}
    for est in ("conventional", "vsme"):
        argv = ["seek", "--distance", "8", "--gain-factor", "0.7", "--estimator", est, "--json"]
        if backward:
            argv.append("--backward")
        assert main(argv) == 0
        text = capsys.readouterr().out
        assert text.count("\n") == 1
        out[est] = json.loads(text)
    for r in out.values():
        for key in ("settle_time_s", "off_track", "status", "peak_current_a", "rms_estimation_error_tracks"):
            assert key in r, key
        assert r["status"] == "ok"
        assert r["distance_tracks"] == (-8.0 if backward else 8.0)
        assert r["settled"] and 0.7e-3 < r["settle_time_s"] < 3e-3  # after the 0.7 ms reference
        assert 0 < r["peak_current_a"] < 1.5  # within the DAC range
    # the discontinuous term (Eq. 41) lowers the estimation error under the -30 % gain error
    assert out["vsme"]["rms_estimation_error_tracks"] < out["conventional"]["rms_estimation_error_tracks"]


def test_seek_plot_writes_png(tmp_path, capsys):
    png = tmp_path / "seek.png"
    assert main(["seek", "--distance", "8", "--plot", str(png)]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "settle time" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv, key",
    [
        (["seek", "--distance", "-3"], "--distance"),
        (["seek", "--distance", "nan"], "--distance"),
        (["seek", "--distance", "8", "--estimator", "kalman"], "--estimator"),
        (["seek", "--distance", "8", "--gain-factor", "0"], "--gain-factor"),
        (["seek", "--distance", "8", "--gain-scale", "-0.7"], "--gain-factor"),
        (["seek", "--distance", "8", "--law", "eq43"], "--law"),
        (["seek", "--distance", "8", "--temperature", "hot"], "--temperature"),
        (["seek", "--distance", "8", "--plot", "x.jpg"], "--plot"),
        (["seek", "--distance", "8", "--seed", "-1"], "--seed"),
        (["seek"], "--distance"),
        (["seek", "--distance", "eight"], "--distance"),
        (["seek", "/nonexistent.toml", "--distance", "8"], "config"),
        (["bench", "--seeks", "0"], "--seeks"),
        (["bench", "--repeats", "0"], "--repeats"),
        (["bench", "--seeks", "ten"], "--seeks"),
        (["bench", "--campaign-seeks", "-1"], "--campaign-seeks"),
        (["bench", "--campaign-seeks", "999"], "--campaign-seeks"),
        (["bench", "--campaign-seeks", "100000000"], "--campaign-seeks"),
        (["bench", "--campaign-seeks", "1e6"], "--campaign-seeks"),
    ],
)
def test_bad_seek_input_exit_2_one_line(argv, key):
    p = run(*argv)
    assert p.returncode == 2, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1, p.stderr
    assert key in lines[0]
    assert "Traceback" not in p.stderr


def test_bad_drive_key_in_config(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text("[drive]\ndac_bits = 0\n")
    p = run("seek", str(cfg), "--distance", "8")
    assert p.returncode == 2 and "drive.dac_bits" in p.stderr and len(p.stderr.strip().splitlines()) == 1


def _fake_bench(**kw):
    """A stand-in for ``run_bench`` that reports three stages (the command's output is
    tested here, not the workload)."""
    for stage in ("compiling", "timing", "roofline"):
        kw["progress"](stage)
    return {"seeks": kw["n_seeks"]}


@pytest.mark.parametrize("quiet", [False, True])
def test_bench_progress_on_stderr_unless_quiet(quiet, monkeypatch, capsys):
    import vsme.simulate.bench as bench

    monkeypatch.setattr(bench, "run_bench", _fake_bench)
    argv = ["bench", "--seeks", "3", "--campaign-seeks", "0", "--json"] + (["--quiet"] if quiet else [])
    assert main(argv) == 0
    cap = capsys.readouterr()
    assert json.loads(cap.out) == {"seeks": 3}
    if quiet:
        assert cap.err == ""
    else:
        lines = [ln for ln in cap.err.strip().splitlines() if "compiling the simulation kernels" not in ln]
        assert [ln.split(":")[1].strip() for ln in lines[:3]] == ["compiling", "timing", "roofline"]
        assert all(ln.startswith("vsme bench: ") for ln in lines)


def test_bench_target_scales_with_the_measured_peak():
    from vsme.simulate.bench import NS_PER_STEP_TARGET, TARGET_PEAK_GFLOPS, step_target_ns

    assert step_target_ns(TARGET_PEAK_GFLOPS) == pytest.approx(NS_PER_STEP_TARGET)
    assert step_target_ns(TARGET_PEAK_GFLOPS / 2) == pytest.approx(2 * NS_PER_STEP_TARGET)
    assert step_target_ns(0.0) != step_target_ns(0.0)  # NaN: no peak measured, no target met
