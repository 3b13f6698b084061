"""The ``vsme design`` and ``vsme config`` commands, in a subprocess (``python -m vsme``)
and in-process through ``vsme.cli.main.main`` (captured with capsys).

Reference values: paper Eq. 38 (L_mr = [3.5386e-1, 3.3564e3], K = 6.0045e2),
Sec. 3.1 (poles [0.2593 +- 0.3192j, 0.9590]; Eq. 36 eigenvalues with the Eq. 39 G:
[0.959, 0.658, 0.584, 0.259 +- 0.319j]), design notes (alpha = 0.86968,
epsilon = 0.13032, Eq. 28 G = [3137.9, 0.24905]).
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from vsme.cli.main import main

ROOT = Path(__file__).resolve().parents[1]


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "vsme", *args], capture_output=True, text=True, cwd=ROOT, timeout=120
    )


@pytest.fixture(scope="module")
def preset_json() -> dict:
    p = run("design", "--json")
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout)


# --------------------------------------------------------------------------- the table


TABLE_NUMBERS = [
    "0.35386",  # Eq. 38, L_mr[0] (5 digits)
    "3356.4",  # Eq. 38, L_mr[1] = 3.3564e3
    "600.45",  # Eq. 38, K = 6.0045e2
    "0.2593+0.3192j",  # Sec. 3.1
    "0.2593-0.3192j",
    "0.9590",
    "0.86968",  # design notes, alpha
    "0.13032",  # design notes, epsilon
    "3137.9",  # design notes, Eq. 28 G
    "0.24905",
]


#: The preset (the paper's 3 kHz design) misses [analysis]'s 6 dB gain margin from gain
#: factor 1 up (5.17 dB at 1, 2.89 dB at 1.3 on the drive loop): one warning line says so.
PRESET_WARNING = ("vsme design: warning: the drive loop misses the [analysis] margins at 3 of the 5 analysed gain "
                  "factors; the worst: at gain factor 1.3 the vsme loop has gain margin 2.89 dB (minimum 6)\n")


def only_margin_warning(err: str) -> bool:
    """Nothing on stderr but (at most) the margin warning of a loop that misses [analysis]."""
    lines = err.splitlines()
    return len(lines) <= 1 and all(ln.startswith("vsme design: warning: the drive loop misses the [analysis] margins")
                                   for ln in lines)


def test_design_table_subprocess() -> None:
    p = run("design")
    assert p.returncode == 0
    assert p.stderr == PRESET_WARNING
    for s in TABLE_NUMBERS:
        assert s in p.stdout, s


def test_design_table_in_process(capsys) -> None:
    assert main(["design"]) == 0
    out, err = capsys.readouterr()
    assert err == PRESET_WARNING
    for s in TABLE_NUMBERS:
        assert s in out, s
    line = next(ln for ln in out.splitlines() if ln.strip().startswith("L_i"))
    assert "[0.35386, 3356.4]" in line and "all equal" in line


def test_design_table_printed_G(tmp_path: Path) -> None:
    # Eq. 39 G given: Eq. 36 eigenvalues as printed in Sec. 3.1 (the table prints 4 decimals)
    f = tmp_path / "g.toml"
    f.write_text("[regulator]\nhyperplane = [2.7920e4, 3.4652]\n")
    p = run("design", str(f))
    assert p.returncode == 0, p.stderr
    line = next(ln for ln in p.stdout.splitlines() if "closed-loop eigenvalues" in ln)
    for s in ("0.9590", "0.6578", "0.5836", "0.2593-0.3192j", "0.2593+0.3192j"):  # 0.959, 0.658, 0.584, 0.259 +- 0.319j
        assert s in line, (s, line)
    assert "(given)" in p.stdout


# --------------------------------------------------------------------------- JSON


REQUIRED = ["Phi_m", "Gamma_m", "L", "K", "Theta_b", "Theta_d", "alpha", "epsilon", "G", "K_eq",
            "estimator_poles", "closed_loop_eigenvalues"]


def _check_json_shapes(j: dict, n: int = 2, m: int = 1, p: int = 1, r: int = 3, q: int = 1) -> None:
    for k in REQUIRED:
        assert k in j, k
    assert np.asarray(j["Phi_m"]).shape == (n, n)
    assert np.asarray(j["Gamma_m"]).shape == (n, m)
    assert isinstance(j["L"], list) and len(j["L"]) == r
    for Li in j["L"]:
        assert np.asarray(Li).shape == (n, p)
    assert np.asarray(j["K"]).shape == (q, p)
    assert np.asarray(j["Theta_b"]).shape == (n, q)
    assert np.asarray(j["Theta_d"]).shape[0] == n
    assert isinstance(j["alpha"], list) and len(j["alpha"]) == m
    assert isinstance(j["epsilon"], float)
    assert np.asarray(j["G"]).shape == (m, n)
    assert np.asarray(j["K_eq"]).shape == (m, n)
    assert np.asarray(j["estimator_poles"]).shape == (n + q, 2)
    assert np.asarray(j["closed_loop_eigenvalues"]).shape == (2 * n + q, 2)


def test_json_one_object_subprocess() -> None:
    p = run("design", "--json")
    assert p.returncode == 0 and p.stderr == PRESET_WARNING
    assert p.stdout.endswith("\n") and p.stdout.count("\n") == 1  # exactly one line
    obj, end = json.JSONDecoder().raw_decode(p.stdout)
    assert p.stdout[end:].strip() == ""  # nothing after the one object
    assert isinstance(obj, dict)
    _check_json_shapes(obj)


def test_json_paper_numbers(preset_json: dict) -> None:
    j = preset_json
    sig = lambda x, d: float(f"{x:.{d - 1}e}")  # noqa: E731
    for Li in j["L"]:  # Eq. 38, every L_i
        assert sig(Li[0][0], 5) == 3.5386e-1 and sig(Li[1][0], 5) == 3.3564e3
    assert sig(j["K"][0][0], 5) == 6.0045e2  # Eq. 38
    assert sig(j["alpha"][0], 5) == 0.86968 and sig(j["epsilon"], 5) == 0.13032  # design notes
    assert sig(j["G"][0][0], 5) == 3137.9 and sig(j["G"][0][1], 5) == 0.24905  # design notes (Eq. 28)
    poles = np.round(np.array([complex(a, b) for a, b in j["estimator_poles"]]), 4)
    np.testing.assert_array_equal(np.sort_complex(poles), np.sort_complex([0.2593 + 0.3192j, 0.2593 - 0.3192j, 0.959]))


def _same_json(a: object, b: object, path: str = "") -> list[str]:
    """Where two parsed JSON documents differ: keys, lengths, strings, booleans and
    integers exactly, floats to 12 significant digits."""
    if isinstance(a, dict) and isinstance(b, dict):
        if a.keys() != b.keys():
            return [f"{path}: keys {sorted(a)} != {sorted(b)}"]
        return [d for k in a for d in _same_json(a[k], b[k], f"{path}.{k}")]
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [f"{path}: {len(a)} != {len(b)} items"]
        return [d for i, (u, v) in enumerate(zip(a, b, strict=True)) for d in _same_json(u, v, f"{path}[{i}]")]
    if isinstance(a, float) and isinstance(b, float):
        return [] if math.isclose(a, b, rel_tol=1e-12, abs_tol=0.0) else [f"{path}: {a!r} != {b!r}"]
    return [] if type(a) is type(b) and a == b else [f"{path}: {a!r} != {b!r}"]


def test_json_in_process(capsys, preset_json: dict) -> None:
    # The same document as the subprocess prints. Floats agree to 12 digits, not to the
    # last bit: LAPACK's and NumPy's SIMD kernels may round differently with the arrays'
    # memory alignment, which a process that has run other tests does not share with a
    # fresh one (seen with NumPy 1.26: 1-ulp differences in the loop margins).
    assert main(["design", "--json"]) == 0
    out, err = capsys.readouterr()
    assert err == PRESET_WARNING
    assert _same_json(json.loads(out), preset_json) == []
    assert _same_json({"x": [1.0, 2.0]}, {"x": [1.0, 2.0 + 1e-9]}) != []  # the comparison can fail
    assert preset_json["warnings"] == [PRESET_WARNING.removeprefix("vsme design: warning: ").rstrip("\n")]


def test_json_printed_G_eq36(tmp_path: Path) -> None:
    # Sec. 3.1: Eq. 36 eigenvalues with the Eq. 39 G, 3 decimals
    f = tmp_path / "g.toml"
    f.write_text("[regulator]\nhyperplane = [27920.0, 3.4652]\n")
    p = run("design", "--json", str(f))
    assert p.returncode == 0, p.stderr
    j = json.loads(p.stdout)
    ev = np.sort_complex(np.round([complex(a, b) for a, b in j["closed_loop_eigenvalues"]], 3))
    np.testing.assert_array_equal(ev, np.sort_complex([0.959, 0.658, 0.584, 0.259 + 0.319j, 0.259 - 0.319j]))
    assert j["G"] == [[27920.0, 3.4652]]


# --------------------------------------------------------------------------- bad input


BAD = [
    # (file text or None for a missing file, name that must appear in the message)
    (None, "missing.toml"),
    ("[drive\nsampling_hz = 1\n", "not valid TOML"),
    ("[drive]\nmultirate = 3.5\n", "drive.multirate"),
    ('[drive]\nsampling_hz = "15k"\n', "drive.sampling_hz"),
    ("[drive]\nsampling = 15000.0\n", "drive.sampling"),
    ("[drivee]\nmultirate = 3\n", "drivee"),
    ("[drive]\nmultirate = 0\n", "drive.multirate"),
    ("[drive]\nvcm_gain = -1.0\n", "drive.vcm_gain"),
    ("[drive]\nsampling_hz = nan\n", "drive.sampling_hz"),
    ("[estimator]\nbandwidth_hz = 7500.0\n", "estimator.bandwidth_hz"),
    ("[regulator]\ncutoff_hz = 22500.0\n", "regulator.cutoff_hz"),
    ("[regulator]\nhyperplane = [-27920.0, 3.4652]\n", "regulator.hyperplane"),
    ("[estimator]\npoles = [[0.2, 0.3], [0.2, -0.3], [1.5, 0.0]]\n", "estimator.poles"),
    ("[estimator]\npoles = [[0.2, 0.3], [0.2, 0.3], [0.5, 0.0]]\n", "estimator.poles"),
    ("[plant]\nA = [[0.0, 1.0], [-2.0, -3.0]]\nB = [[0.0], [1.0]]\nC = [[0.0, 1.0]]\n", "plant.B"),
    ("[plant]\nA = [[0.0, 1.0], [0.0, 0.0]]\n", "plant.B"),
    # the integral readings and the compensation (vsme.experiments.readings, issue of every seek)
    ("[vsm]\nintegral_release_s = -1e-4\n", "vsm.integral_release_s"),
    ("[vsm]\nintegral_release_s = 2.0\n", "vsm.integral_release_s"),
    ('[vsm]\nintegral_release_s = "0.3ms"\n', "vsm.integral_release_s"),
    ("[vsm]\nintegral_gate_tracks = -0.1\n", "vsm.integral_gate_tracks"),
    ("[vsm]\nintegral_gate_tracks = inf\n", "vsm.integral_gate_tracks"),
    ("[vsm]\ninitial_value_compensation = 1\n", "vsm.initial_value_compensation"),
    ('[regulator]\ndisturbance_compensation = "yes"\n', "regulator.disturbance_compensation"),
    ("[drive]\nspring_damping = -0.1\n", "drive.spring_damping"),
    ("[drive]\nstroke_tracks = 0.5\n", "drive.stroke_tracks"),
    ("[reproduce]\ncalibration_popsize = 0\n", "reproduce.calibration_popsize"),
    ("[reproduce]\nsensitivity_bins = 1\n", "reproduce.sensitivity_bins"),
    ("[reproduce]\nsensitivity_gain = [0.0, 1.3]\n", "reproduce.sensitivity_gain"),
    ("[reproduce]\nevery_seek_seeks = 0\n", "reproduce.every_seek_seeks"),
    ("[reproduce]\nsensitivity_damping = []\n", "reproduce.sensitivity_damping"),
    ("[reproduce]\nsensitivity_damping = [0.5, -2.0]\n", "reproduce.sensitivity_damping[1]"),
    ("[reproduce]\nsensitivity_damping_seeks = 0\n", "reproduce.sensitivity_damping_seeks"),
    ("[reproduce]\nquick_sensitivity_damping_seeks = 1.5\n", "reproduce.quick_sensitivity_damping_seeks"),
    # any drive (issue 8): notches, the loop analysis, the automatic design, plant forms
    ("[notch]\nfilters = [[4100.0, -20.0]]\n", "notch.filters[0]"),
    ("[notch]\nfilters = [[30000.0, -20.0, 0.05]]\n", "notch.filters[0][0]"),
    ('[notch]\nfilters = "4100"\n', "notch.filters"),
    ('[notch]\nauto = "yes"\n', "notch.auto"),
    ("[notch]\nringing_damping = -0.01\n", "notch.ringing_damping"),
    ("[notch]\nringing_damping = 0.2\n", "notch.ringing_damping"),
    ('[notch]\nringing_damping = "light"\n', "notch.ringing_damping"),
    ("[notch]\nringing_damping = 0.01\n", "notch.ringing_damping"),
    ("[analysis]\ngain_factors = []\n", "analysis.gain_factors"),
    ("[analysis]\ngain_factors = [0.7, -1.0]\n", "analysis.gain_factors[1]"),
    ("[analysis]\nmin_phase_margin_deg = 200.0\n", "analysis.min_phase_margin_deg"),
    ("[analysis]\nmin_gain_margin_db = -3.0\n", "analysis.min_gain_margin_db"),
    ('[estimator]\nbandwidth_hz = "autox"\n', "estimator.bandwidth_hz"),
    ("[estimator]\nbandwidth_hz = -5.0\n", "estimator.bandwidth_hz"),
    ("[estimator]\nmode_damping = 0.0\n", "estimator.mode_damping"),
    ("[estimator]\nmode_damping = 1.5\n", "estimator.mode_damping"),
    ('[plant]\ndesign_model = "flexible"\n', "plant.design_model"),
    ('[drive]\ndisturbance_units = "newton"\n', "drive.disturbance_units"),
    ("[drive]\nspring_damping = 20.0\n", "drive.spring_damping"),
    ("[drive.transfer_function]\nnum = [1.0]\n", "drive.transfer_function.den"),
    ("[drive.transfer_function]\nnum = [1.0, 0.0, 0.0]\nden = [1.0, 0.0]\n", "drive.transfer_function.num"),
    ("[drive.transfer_function]\nnum = [1e4]\nden = [0.0, 0.0]\n", "drive.transfer_function.den"),
    ('[drive.transfer_function]\nnum = ["a"]\nden = [1.0, 0.0, 0.0]\n', "drive.transfer_function.num[0]"),
    ('[drive.transfer_function]\nnum = [1e4]\nden = [1.0, 0.0, 0.0]\noutput = "inches"\n',
     "drive.transfer_function.output"),
    ("[drive.state_space]\nA = [[0.0, 1.0], [0.0, 0.0]]\nB = [[0.0], [1e4]]\n", "drive.state_space.C"),
    ("[drive.state_space]\nA = [[0.0, 1.0], [0.0]]\nB = [[0.0], [1e4]]\nC = [[1.0, 0.0]]\n", "drive.state_space.A[1]"),
    ("[drive.state_space]\nA = [[0.0, 1.0], [0.0, 0.0]]\nB = [[0.0], [1e4], [1.0]]\nC = [[1.0, 0.0]]\n",
     "drive.state_space"),
    ("[drive.state_space]\nA = [[0.0, 1.0], [0.0, 0.0]]\nB = [[0.0], [1e4]]\nC = [[1.0, 0.0]]\nfoo = 1\n",
     "drive.state_space.foo"),
    ("[drive]\nmodes = [[0.0, 0.5, 1.0], [0.0, 0.5, 1.0]]\n", "drive.modes[1].frequency_hz"),
    ("[drive]\nmodes = [[4100.0, 0.02, -0.1]]\n[drive.transfer_function]\nnum = [1e4]\nden = [1.0, 0.0, 0.0]\n",
     "drive.modes"),
    # inputs mean what they say (issue 20): present is given, bounds by ratio, not by unit
    ("[drive]\nvcm_gain = 1e4\n[drive.transfer_function]\nnum = [2e4]\nden = [1.0, 0.0, 0.0]\n", "drive.vcm_gain"),
    ("[drive]\nspring_hz = 0.0\n[drive.transfer_function]\nnum = [1e4]\nden = [1.0, 0.0, 0.0]\n", "drive.spring_hz"),
    ('[drive.transfer_function]\noutput = "tracks"\n', "drive.transfer_function.output"),
    ('[plant]\nA = [[0.0, 1.0], [0.0, 0.0]]\nB = [[0.0], [1e4]]\nC = [[1.0, 0.0]]\ndesign_model = "full"\n',
     "plant.design_model"),
    ("[plant]\nA = [[0.0, 1.0], [0.0, 0.0]]\nB = [[0.0], [1e4]]\nC = [[1.0, 0.0], [0.0, 1.0]]\n", "plant.C"),
    ("[plant]\nA = [[0.0, 1.0], [0.0, 0.0]]\nB = [[0.0, 1.0], [1e4, 0.0]]\nC = [[1.0, 0.0]]\n", "plant.B"),
    ("[estimator]\npoles = [[0.2593, 0.3192], [0.2593, -0.3192], [0.959, 0.0]]\nbandwidth_hz = 3000.0\n",
     "estimator.bandwidth_hz"),
    ("[drive]\nvcm_gain = 0.0\n", "drive.vcm_gain"),
    ("[drive]\nvcm_gain = 1e-300\n", "drive.vcm_gain"),
    ("[drive]\ndac_full_scale_a = 0.0\n", "drive.dac_full_scale_a"),
    ("[drive]\nbias_current_a = -2.0\n", "drive.bias_current_a"),
    ("[drive]\ntorque_noise_a = 1.5\n", "drive.torque_noise_a"),
    ("[drive]\ndac_full_scale_a = 2e-4\n", "drive.friction_breakaway_a"),
    ("[drive]\ndelay_s = 1.1e-3\n", "drive.delay_s"),
    # the drive population (issue 17): the population, the reference, the actuator model, the rule's sizes
    ("[design_population]\ngain_factor = [1.3, 0.7]\n", "design_population.gain_factor"),
    ("[design_population]\ngain_factor = [0.0, 1.3]\n", "design_population.gain_factor[0]"),
    ("[design_population]\ngain_factor = [0.7]\n", "design_population.gain_factor"),
    ("[design_population]\ngain_points = 1\n", "design_population.gain_points"),
    ("[design_population]\ngain_points = 2.5\n", "design_population.gain_points"),
    ('[design_population]\ntemperature = "hot"\n', "design_population.temperature"),
    ("[design_population]\nquantile = 0.0\n", "design_population.quantile"),
    ("[design_population]\nquantile = 1.5\n", "design_population.quantile"),
    ('[design_population]\nquantile = "worst"\n', "design_population.quantile"),
    ("[design_population]\nfriction_level = [2.0, 1.0]\n", "design_population.friction_level"),
    ('[seek]\nreference_gain = "measured"\n', "seek.reference_gain"),
    ("[seek]\ncalibration_error = -0.1\n", "seek.calibration_error"),
    ("[seek]\ncalibration_error = nan\n", "seek.calibration_error"),
    ('[plant]\ndesign_model = "actuator"\n', "plant.design_model"),
    ("[drive.state_space]\nA = [[0.0, 1.0, 0.0], [0.0, -10.0, 10000.0], [0.0, -10.0, -10000.0]]\n"
     "B = [[0.0], [0.0], [10000.0]]\nC = [[1.0, 0.0, 0.0]]\n[plant]\ndesign_model = \"actuator\"\n"
     "[estimator]\nmodel_delay = true\n", "plant.design_model"),
    ('[population]\nlaw = "eq43"\n', "population.law"),
    ('[vsm]\nlaw = "eq40"\n', "vsm.law"),
    ("[reproduce]\nrobustness_seeks = 0\n", "reproduce.robustness_seeks"),
    ("[reproduce]\nrelease_curve_seeks = 1.5\n", "reproduce.release_curve_seeks"),
    ("[reproduce]\nrobust_tuning_seeks = -1\n", "reproduce.robust_tuning_seeks"),
    ("[reproduce]\nquick_robust_tuning_seeks = 0\n", "reproduce.quick_robust_tuning_seeks"),
    ("[reproduce]\nquick_release_curve_seeks = 0\n", "reproduce.quick_release_curve_seeks"),
    ("[reproduce]\nquick_robustness_seeks = 0\n", "reproduce.quick_robustness_seeks"),
]


def _write(tmp_path: Path, text: str | None) -> str:
    f = tmp_path / "missing.toml" if text is None else tmp_path / "c.toml"
    if text is not None:
        f.write_text(text)
    return str(f)


def _check_one_line_error(rc: int, out: str, err: str, name: str) -> None:
    assert rc == 2, (rc, err)
    assert out == ""
    assert "Traceback" not in err
    lines = err.splitlines()
    assert len(lines) == 1 and err.endswith("\n"), err
    assert lines[0].startswith("vsme design: error: "), lines[0]
    assert name in lines[0], (name, lines[0])


@pytest.mark.parametrize("text,name", BAD)
@pytest.mark.parametrize("as_json", [False, True])
def test_bad_input_in_process(tmp_path: Path, capsys, text, name, as_json) -> None:
    args = ["design", _write(tmp_path, text)] + (["--json"] if as_json else [])
    rc = main(args)
    out, err = capsys.readouterr()
    _check_one_line_error(rc, out, err, name)


@pytest.mark.parametrize("text,name", [BAD[0], BAD[2], BAD[4], BAD[6], BAD[11]])
def test_bad_input_subprocess(tmp_path: Path, text, name) -> None:
    p = run("design", "--json", _write(tmp_path, text))
    _check_one_line_error(p.returncode, p.stdout, p.stderr, name)


@pytest.mark.parametrize("path,why", [("", "empty"), ("x.txt", ".png"), ("/proc/x.png", "/proc"),
                                      ("no/such/dir/x.png", "does not exist")])
def test_bad_plot_path(tmp_path: Path, capsys, monkeypatch, path, why) -> None:
    monkeypatch.chdir(tmp_path)
    rc = main(["design", "--plot", path])
    out, err = capsys.readouterr()
    _check_one_line_error(rc, out, err, "--plot")
    assert why in err and not list(tmp_path.iterdir())


def test_unknown_key_suggestion_cli(tmp_path: Path, capsys) -> None:
    rc = main(["design", _write(tmp_path, "[drive]\nsampling = 15000.0\n")])
    _, err = capsys.readouterr()
    assert rc == 2 and "did you mean 'sampling_hz'" in err


def test_usage_error_one_line() -> None:
    p = run("design", "--jsonn")
    assert p.returncode == 2 and p.stdout == ""
    assert len(p.stderr.splitlines()) == 1 and "--jsonn" in p.stderr and "Traceback" not in p.stderr


def test_a_long_error_keeps_its_short_quoted_names_and_cuts_only_a_long_value() -> None:
    from vsme.cli.main import _one_line

    # an error naming a directory, many failing chunks, and a file (three short quoted names):
    # the quotes of two names never pair up across the text between them
    text = ("--verify: 'V1': 3 of 4 chunks fail verification: "
            + "".join(f"chunk-{k}.parquet: corrupt (its content changed); " for k in range(3))
            + "also in the directory: 1 file(s) vsme did not write ('notes.txt'), left alone")
    assert len(text) > 200 and _one_line(text) == text
    long = "x" * 300  # a value argparse echoes whole is cut in its middle
    line = _one_line(f"argument --seeks: invalid int value: '{long}'")
    assert line == f"argument --seeks: invalid int value: '{'x' * 97}...{'x' * 97}' (300 characters)"


def test_model_delay_key_adds_the_lag_state(tmp_path: Path) -> None:
    """``[estimator] model_delay``: Table 1's 20 us delay is below Tm = 22.2 us, so the
    fractional-delay ZOH (Franklin, Powell & Workman, Sec. 4.3.4) adds one lag state
    holding u(k-1); its estimator pole is deadbeat and the integral gain is unchanged."""
    p = run("design", "--json", _write(tmp_path, "[estimator]\nmodel_delay = true\n"))
    assert p.returncode == 0 and only_margin_warning(p.stderr), p.stderr
    j = json.loads(p.stdout)
    Tm, kf, td = 1 / 45000, 1e4, 20e-6
    Phi = np.array(j["Phi_m"])
    assert Phi.shape == (3, 3) and np.all(Phi[2] == 0.0)  # the lag state is a pure shift
    np.testing.assert_allclose(j["Gamma_m"], [[kf * (Tm - td) ** 2 / 2], [kf * (Tm - td)], [1.0]], rtol=1e-9)
    assert min(abs(complex(*z)) for z in j["estimator_poles"]) < 1e-12  # deadbeat lag pole
    assert j["K"][0][0] == pytest.approx(600.45, abs=5e-3)


# --------------------------------------------------------------------------- vsme config


def test_config_roundtrip(tmp_path: Path, preset_json: dict) -> None:
    p = run("config")
    assert p.returncode == 0 and p.stderr == ""
    data = tomllib.loads(p.stdout)  # parses as TOML
    assert {"drive", "plant", "estimator", "regulator", "vsm"} <= set(data)
    assert data["drive"]["multirate"] == 3 and data["drive"]["sampling_hz"] == 15000.0  # Table 1
    f = tmp_path / "preset.toml"
    f.write_text(p.stdout)
    q = run("design", "--json", str(f))
    assert q.returncode == 0, q.stderr
    assert json.loads(q.stdout) == preset_json  # the same design


def test_config_in_process(capsys) -> None:
    assert main(["config"]) == 0
    out, err = capsys.readouterr()
    assert err == "" and tomllib.loads(out)["estimator"]["bandwidth_hz"] == 3000.0  # Sec. 3.1


def test_config_commented_examples_work(tmp_path: Path, capsys) -> None:
    # uncommenting the example lines of the preset gives valid designs; the hyperplane
    # example is Eq. 39, so Eq. 36 becomes the printed [0.959, 0.658, 0.584, 0.259 +- 0.319j]
    assert main(["config"]) == 0
    text = capsys.readouterr().out
    lines, section = [], ""
    for line in text.splitlines():
        if line.startswith("["):
            section = line.strip("[] ")
        if section in ("plant", "estimator", "regulator") and line.startswith("# ") and " = " in line:
            line = line[2:]
        elif section == "estimator" and line.startswith(("bandwidth_hz", "integral_hz")):
            line = "# " + line  # the poles replace them: both given is a contradiction
        lines.append(line)
    f = tmp_path / "all.toml"
    f.write_text("\n".join(lines))
    assert main(["design", "--json", str(f)]) == 0
    j = json.loads(capsys.readouterr().out)
    ev = np.sort_complex(np.round([complex(a, b) for a, b in j["closed_loop_eigenvalues"]], 3))
    np.testing.assert_array_equal(ev, np.sort_complex([0.959, 0.658, 0.584, 0.259 + 0.319j, 0.259 - 0.319j]))


# --------------------------------------------------------------------------- import hygiene


def test_design_does_not_import_numba() -> None:
    code = (
        "import sys, io, contextlib\n"
        "from vsme.cli.main import main\n"
        "buf = io.StringIO()\n"
        "with contextlib.redirect_stdout(buf):\n"
        "    rc = main(['design'])\n"
        "assert rc == 0 and '600.45' in buf.getvalue()\n"
        "assert 'numba' not in sys.modules, 'numba imported'\n"
    )
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert p.returncode == 0, p.stderr


def test_the_margin_warning_goes_with_the_margins(tmp_path: Path, capsys) -> None:
    """A loop that meets [analysis] at every analysed gain factor gives no warning;
    criteria the preset misses only at the strongest drive name that gain factor, the
    estimator and the margin (the preset's vsme loop at gain 1.3: 19.4 deg, 2.89 dB;
    at gain 1: 27.6 deg, 5.17 dB, design notes)."""
    f = _write(tmp_path, "[analysis]\nmin_phase_margin_deg = 19.0\nmin_gain_margin_db = 2.5\n")
    assert main(["design", f]) == 0
    assert capsys.readouterr().err == ""
    f = _write(tmp_path, "[analysis]\nmin_phase_margin_deg = 20.0\nmin_gain_margin_db = 2.5\n")
    assert main(["design", f]) == 0
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "at 1 of the 5 analysed gain factors" in err, err
    assert "at gain factor 1.3 the vsme loop has phase margin 19.4 deg (minimum 20)" in err, err
    f = _write(tmp_path, "[analysis]\ngain_factors = [0.7, 1.3]\n")  # the population's points are analysed too
    assert main(["design", f]) == 0
    assert capsys.readouterr().err == PRESET_WARNING
