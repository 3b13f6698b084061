"""The generated C: it compiles without a warning (host and Cortex-M), it is the
Python kernel code for code in double, and it is statistically the same controller in
float and fixed point (small sizes here; the full sizes in
``benchmarks/codegen_equivalence.py``, whose figures the README quotes)."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import vsme
from vsme._errors import ParameterError
from vsme.codegen import build, generate
from vsme.config.loader import default_config
from vsme.experiments import equivalence as eq
from vsme.experiments.context import make_context
from vsme.experiments.random_seeks import paper_population
from vsme.simulate.controllers import controller_spec, generated, range_extremes
from vsme.simulate.seeks import SeekSpec, recorded_seek, simulate_seeks

#: A design with every optional part of the kernel: modelled delay (a lag state fed by
#: the reference current), a notch, initial-value compensation, disturbance
#: compensation, conditional integration, the Eq. 42 law with gamma > 0.
FULL = {"estimator": {"model_delay": True}, "notch": {"filters": [[4100.0, -20.0, 0.05]]},
        "vsm": {"initial_value_compensation": True, "integral_gate_tracks": 0.05, "law": "eq42", "gamma": 0.5},
        "regulator": {"disturbance_compensation": True}}


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "vsme", *args], capture_output=True, text=True, timeout=600)


@pytest.fixture(scope="module")
def ctx():
    return make_context(quick=True)


@pytest.fixture(scope="module")
def paper(ctx):
    """The paper's random-seek controller (VSME, Eq. 42) and its population at the special temperature."""
    return ctx.controller("vsme", "eq42"), eq.population_spec(paper_population(ctx), ctx.seed, 160, ctx.special_scale)


def _mixed(system, n, first=0):
    d = eq.mixed_distances(n, system.drive.stroke_tracks, seed=first)
    g = np.resize([1.0, 0.7, 1.3], n)
    return SeekSpec(d, g, 1.0, 1.0, np.arange(first, first + n, dtype=np.uint64))


EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@pytest.mark.parametrize("which", ["paper", "full", "conventional", "nss", "fpw"])
def test_c_double_is_the_python_kernel_code_for_code(which, paper):
    """Every DAC code of every update, and every metric, of seeks of mixed distances
    (1 track to the stroke, both directions, VCM gain 0.7 to 1.3). Also on two
    published drives (``examples/``, sources there): NSS, whose rigid body sits on a
    90 Hz spring, and FPW, whose rigid body has a 12.5 1/s viscous pole: the C's seek
    duration rule with the spring and the damping is Python's to the bit."""
    if which == "paper":
        system = paper[0]
    elif which == "full":
        system = vsme.SeekSystem.from_config(default_config().with_overrides(**FULL))
        assert system.design.model.n == 3 and len(system.design.notches) == 1
    elif which in ("nss", "fpw"):
        from vsme.config.loader import load_config

        system = vsme.SeekSystem.from_config(load_config(EXAMPLES / f"{which}.toml"))
        assert system.drive.rigid_body_coefficients != (0.0, 0.0)
        if which == "fpw":  # its weak actuator makes long seeks long: up to 100 tracks here
            spec = _mixed(system, 12, first=7)
            spec = SeekSpec(np.clip(spec.distance_tracks, -100.0, 100.0), spec.gain_factor, 1.0, 1.0, spec.seek_id)
            res = eq.identical_codes(system, spec)
            assert res["mismatches"] == 0 and res["metric_mismatches"] == 0, res
            return
    else:
        system = vsme.SeekSystem.from_config(estimator="conventional")
    res = eq.identical_codes(system, _mixed(system, 12, first=7))
    assert res["updates"] > 12 * 300
    assert res["mismatches"] == 0 and res["metric_mismatches"] == 0, res


def test_float_and_fixed_are_the_double_controller_on_random_seeks(paper):
    """Paired on the same seeks: off-track probability (exact McNemar), median settle
    time (Wilcoxon signed-rank) not significantly different at the 5 % level."""
    system, spec = paper
    res = eq.population_comparison(system, spec)
    ref = res["c-double"]
    for k in ("c-float", "c-fixed"):
        r = res[k]
        assert r["mcnemar_p"] >= 0.05 and r["wilcoxon_p"] >= 0.05, (k, r)
        assert abs(r["settle_p50_s"] - ref["settle_p50_s"]) <= system.design.model.Ts, (k, r)
    # fixed point follows double to within one DAC code on these seeks
    assert res["c-fixed"]["max_dac_code_difference"] <= 1, res["c-fixed"]


def test_sinusoid_tracking_in_c(ctx, paper):
    """The 500 Hz sinusoid of Figs. 5-7 (tabulated reference, through PREFIX_follow) on
    the random-seek controller with the VCM gain +30 %: c-double exactly the Python
    kernel, c-fixed within 2 % on every error measure (the paper's own cases at full
    size: benchmarks/codegen_equivalence.py)."""
    from vsme.experiments.sinusoid import run_case
    from vsme.simulate.controllers import use_controller

    system = paper[0]
    g = ctx.cfg.reproduce.sin_gain_factor
    out = {}
    for k in ("python", "c-double", "c-fixed"):
        with use_controller(k):
            out[k] = run_case(ctx, system, 500, g, 10)
    keys = ("rms_est_error", "rms_position_error", "est_error_at_f")
    assert all(out["c-double"][key] == out["python"][key] for key in keys)
    for key in keys:
        assert abs(out["c-fixed"][key] / out["c-double"][key] - 1.0) <= 0.02, (key, out)


@pytest.mark.parametrize("precision", ["double", "float", "fixed"])
def test_the_c_compiles_with_every_warning_as_an_error(precision, tmp_path):
    systems = [vsme.SeekSystem.from_config(), vsme.SeekSystem.from_config(estimator="conventional")]
    if precision != "fixed":
        systems.append(vsme.SeekSystem.from_config(default_config().with_overrides(**FULL)))
    for i, system in enumerate(systems):
        gen = generated(system, precision, f"ctl{i}", simulate=recorded_seek)
        (tmp_path / f"ctl{i}.h").write_text(gen.header)
        c = tmp_path / f"ctl{i}.c"
        c.write_text(gen.source)
        assert build.check_warnings(c) == []
        assert build.check_warnings(c, defines=(f"CTL{i}_DIAGNOSTICS",)) == []
        assert "float" not in gen.source.split("#ifdef")[0] or precision != "fixed"


def _firmware(text: str, macro: str) -> str:
    """``text`` without its comments and its ``#ifdef macro`` blocks (the simulation build)."""
    text = re.sub(r"/\*.*?\*/", "", text, flags=re.S)
    out, depth = [], 0
    for ln in text.splitlines():
        if ln.strip() == f"#ifdef {macro}":
            depth += 1
        elif depth and ln.strip().startswith("#endif"):
            depth -= 1
        elif not depth:
            out.append(ln)
    return "\n".join(out)


def test_fixed_point_has_no_floating_point_outside_the_simulation_entry_points():
    gen = generated(vsme.SeekSystem.from_config(), "fixed", "vsme_ctrl", simulate=recorded_seek)
    for text in (gen.header, gen.source):
        fw = _firmware(text, "VSME_CTRL_DIAGNOSTICS")
        assert "vsme_ctrl_frame" in fw
        found = set(re.findall(r"\b(double|float|math\.h|sqrt|floor)\b", fw))
        assert not found, found
    # the check sees floating point where there is some
    assert "double" in _firmware(generated(vsme.SeekSystem.from_config(), "double", "vsme_ctrl").source,
                                 "VSME_CTRL_DIAGNOSTICS")


def test_fixed_point_report():
    system = vsme.SeekSystem.from_config()
    gen = generated(system, "fixed", "vsme_ctrl", simulate=recorded_seek)
    for row in gen.fixed.formats_table():
        assert row["range_si"] >= row["needed_si"], row
    errs = gen.fixed.coefficient_errors()
    assert max(errs.values()) < 1e-3, errs
    ev = gen.eigenvalues
    assert ev["max_abs_difference"] < 1e-5 and ev["max_modulus_quantised"] < 1.0, ev
    # the range analysis replays every seek it simulated
    assert gen.fixed.extremes.seeks == 66 and gen.fixed.extremes.updates > 66 * 300


def test_a_design_the_fixed_format_cannot_hold_is_refused():
    cfg = default_config().with_overrides(drive={"adc_bits": 15, "stroke_tracks": 120000.0})
    system = vsme.SeekSystem.from_config(cfg)
    generate(controller_spec(system), "double")  # double holds it
    with pytest.raises(ParameterError) as e:
        generate(controller_spec(system), "fixed", extremes=range_extremes(system, recorded_seek))
    assert e.value.name == "drive.stroke_tracks"


@pytest.mark.skipif(build.cross_compiler() is None, reason="arm-none-eabi-gcc is not installed")
@pytest.mark.parametrize("target", sorted(build.TARGETS))
def test_cross_compiles_for_cortex_m(target, tmp_path):
    _, precisions = build.TARGETS[target]
    for p in precisions:
        gen = generated(vsme.SeekSystem.from_config(), p, "vsme_ctrl", simulate=recorded_seek)
        (tmp_path / "vsme_ctrl.h").write_text(gen.header)
        c = tmp_path / "vsme_ctrl.c"
        c.write_text(gen.source)
        r = build.cross_compile(c, target)
        assert r.messages == () and r.text > 0 and r.data == 0, r
        assert r.soft_float == (), r
        if p == "fixed":
            assert not any(s.startswith("__aeabi") for s in r.undefined), r


@pytest.mark.parametrize("argv, key", [
    (["codegen", "--out", "{tmp}/o", "--precision", "quad"], "--precision"),
    (["codegen", "--out", "{tmp}/o", "--name", "9lives"], "--name"),
    (["codegen", "--out", "{tmp}/o", "--name", "int"], "--name"),
    (["codegen", "--out", "{file}/sub"], "--out"),
    (["codegen", "{cfg}", "--out", "{tmp}/o", "--precision", "fixed"], "drive.stroke_tracks"),
    (["seek", "--distance", "8", "--controller", "c-quad"], "--controller"),
    (["seek", "--distance", "8.5", "--controller", "c-fixed"], "--distance"),
    (["campaign", "--seeks", "10", "--out", "{tmp}/c", "--controller", "matlab"], "--controller"),
    (["reproduce", "--quick", "--out", "{tmp}/r", "--controller", "c-"], "--controller"),
    # published drives whose rigid body has a spring (NSS) or a viscous pole (FPW), examples/
    (["codegen", "{ex}/nss.toml", "--out", "{tmp}/o", "--precision", "float"], "drive.spring_hz"),
    (["codegen", "{ex}/nss.toml", "--out", "{tmp}/o", "--precision", "fixed"], "drive.spring_hz"),
    (["codegen", "{ex}/fpw.toml", "--out", "{tmp}/o", "--precision", "fixed"], "drive: --precision fixed"),
    # a lag state in the design model: the key that made it (GPK's design model is the actuator's, examples/)
    (["codegen", "{ex}/gpk.toml", "--out", "{tmp}/o", "--precision", "fixed"], "error: plant.design_model:"),
    (["seek", "{ex}/gpk.toml", "--distance", "10", "--controller", "c-fixed"], "error: plant.design_model:"),
    (["codegen", "{md}", "--out", "{tmp}/o", "--precision", "fixed"], "error: estimator.model_delay:"),
])
def test_bad_input_exits_2_with_one_line(argv, key, tmp_path):
    f = tmp_path / "a_file"
    f.write_text("x")
    cfg = tmp_path / "big.toml"
    cfg.write_text("[drive]\nadc_bits = 15\nstroke_tracks = 120000.0\n")
    md = tmp_path / "model_delay.toml"
    md.write_text("[estimator]\nmodel_delay = true\n")
    p = run(*[a.format(tmp=tmp_path, file=f, cfg=cfg, ex=EXAMPLES, md=md) for a in argv])
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 2 and len(lines) == 1 and key in lines[0], p.stderr


def test_codegen_takes_law_none(tmp_path, capsys):
    """``--law none`` (the integral observer alone, the law examples/nss.toml sets) as
    ``seek`` and ``follow`` take it: the controller is generated with the law named."""
    from vsme.cli.main import main

    assert main(["codegen", "--out", str(tmp_path), "--law", "none"]) == 0
    assert "(double, vsme, law none)" in capsys.readouterr().out


def test_codegen_writes_the_files_and_reports_sizes(tmp_path, monkeypatch, capsys):
    from vsme.cli.main import main

    assert main(["codegen", "--out", str(tmp_path), "--precision", "fixed"]) == 0
    out = capsys.readouterr().out
    assert (tmp_path / "vsme_ctrl.h").read_text().count("vsme_ctrl_frame") >= 1
    src = (tmp_path / "vsme_ctrl.c").read_text()
    assert f"generated by vsme {vsme.__version__}" in src and "config fingerprint: " in src
    assert "Q30.1 PES code" in out and "closed-loop eigenvalues" in out and "no warning" in out
    if build.cross_compiler() is not None:
        assert "cortex-m4" in out and ".text" in out and "soft-float helpers: none" in out
    monkeypatch.setattr(build, "cross_compiler", lambda: None)
    assert main(["codegen", "--out", str(tmp_path / "b")]) == 0
    assert "arm-none-eabi-gcc not installed" in capsys.readouterr().out


def test_seek_and_campaign_run_the_c(tmp_path, capsys):
    import json

    from vsme.cli.main import main

    assert main(["seek", "--distance", "8", "--controller", "c-fixed", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["controller"] == "c-fixed" and r["settled"]
    cfg = tmp_path / "pop.toml"
    cfg.write_text("[population]\ndistance_max_tracks = 2000.0\n")
    assert main(["campaign", str(cfg), "--seeks", "24", "--out", str(tmp_path / "c"), "--workers", "1",
                 "--controller", "c-fixed", "--quiet"]) == 0
    man = json.loads((tmp_path / "c" / "manifest.json").read_text())
    assert man["identity"]["controller"] == "c-fixed"


def test_fractional_distances_and_measurement_excitation_are_refused():
    system = vsme.SeekSystem.from_config()
    with pytest.raises(ParameterError) as e:
        simulate_seeks(SeekSpec.uniform(8.5, 1), system, controller="c-double")
    assert e.value.name == "controller" and "whole tracks" in e.value.reason
    with pytest.raises(ParameterError):
        simulate_seeks(SeekSpec.uniform(8.0, 1, duration_s=0.002), system, controller="c-double",
                       excitation_y=np.ones(3) * 1e-7)


def test_the_generated_interface_is_documented():
    gen = generated(vsme.SeekSystem.from_config(), "double", "vsme_ctrl")
    h = gen.header
    for name in ("vsme_ctrl_init", "vsme_ctrl_start_seek", "vsme_ctrl_frame", "vsme_ctrl_follow", "vsme_ctrl_state"):
        assert name in h
    assert "malloc" not in gen.source and "static double" not in gen.source.replace("static double vsme_ctrl", "")
    assert Path(build.__file__).exists()
