"""``vsme fit``: a ``[drive]`` modal table fitted to a measured frequency response.

The measured responses are made from known modal tables, with noise:

* **the preset drive** (``vsme config``): :data:`vsme.plant.modes.DEFAULT_MODES`,
  ``K_f = 1e4`` rad/(s^2 A) and the 20 us delay, from
  ``DriveModel.from_config(default_config()).linear_model()`` (76200 TPI, 47.5 mm arm);
* **the IEEJ/NSS HDD benchmark ver. 1** (Hirata & Hara, HDD benchmark working group of
  the IEE of Japan, 2007; ``hdd_plantparam_v1.m``): ``Kf/m = 0.9512 N/A / 1e-3 kg``,
  track pitch ``Tp = 2.54e-7 m`` (100 kTPI), so the plant in tracks has the gain
  ``Kp = (Kf/m)/Tp = 3.745e9`` tracks/(s^2 A); its first row (90 Hz, damping 0.5,
  gain 1.0) is the rigid body on its low-frequency pivot mode, here ``spring_hz = 90``,
  ``spring_damping = 0.5``; then the modes [4100, 0.02, -1.0], [8200, 0.02, 1.0],
  [12300, 0.02, -1.0], [16400, 0.02, 1.0], [3000, 0.005, 0.01], [5000, 0.001, 0.03];
  input delay ``Td = 10 us``; sampled at 7200 rpm x 220 servo sectors = 26.4 kHz with
  ``r = 2``. The benchmark gives head position in metres; the pivot-to-head length
  (the preset 47.5 mm) only converts it to rad (``vcm_gain = (Kf/m) / arm``).

Each response is computed from the state space, ``C (j omega I - A)^-1 B e^{-j omega Td}``
(not from the modal formula the fit uses), on 10 Hz to 20 kHz in steps of 2.5 Hz
(7997 lines, as an FFT analyser gives them), in tracks per A, and multiplied by
``1 + 0.01 (a + j b) / sqrt(2)`` with ``a, b`` standard normal from a seeded
``numpy.random.Generator``: complex noise of 1 % RMS.

Tolerances. The brief's: the fit within 1 dB and 5 deg of the data over the band,
frequencies within 1 %. Against the noise-free response the fit must be within
0.1 dB / 1 deg (a tenth of that criterion: the noise itself reaches 0.3 dB / 2 deg
at its largest over 8000 points, and the fit averages it). Dampings and gains within
5 % of the true values; delay and ``vcm_gain`` within 1 %. Every recovered value must
also lie within 5 of the fit's own standard errors (from its Jacobian and residual):
a check that fails if the fit is biased, and is met by chance with probability
~1e-6 per value if the errors are right (over 12 other seeds of both drives the
errors were 1.0 standard error RMS, 3.4 at most; ``vcm_gain`` carries a bias of
about ``sigma^2 = 1e-4`` from weighting by the noisy ``1/|H|``, 1.7 standard errors
RMS on the preset drive). With 2.5 Hz lines every mode is identifiable, the
narrowest included: the 5 kHz, ``zeta = 0.001`` mode has 4 lines inside its
half-power bandwidth ``2 zeta f = 10 Hz``, and its standard errors are 0.014 Hz,
1.6e-6 and 2e-5 (on 0.03); the 3 kHz mode's damping is the least certain value,
0.7 % of it.
"""

from __future__ import annotations

import json
import math
import tomllib

import numpy as np
import pytest

from vsme import ConfigError, ParameterError
from vsme.cli.main import main
from vsme.config.loader import default_config, load_config
from vsme.plant.drive import DriveModel, track_pitch_rad
from vsme.plant.fit import CRITERION_DB, CRITERION_DEG, MAX_MODES, MIN_POINTS, fit_modal, fit_toml, read_frf
from vsme.plant.modes import DEFAULT_MODES, modal_state_space, modal_table

F_HZ = np.arange(10.0, 20000.0 + 1e-9, 2.5)
NOISE = 0.01

# IEEJ/NSS HDD benchmark ver. 1 (hdd_plantparam_v1.m)
IEEJ_KF_M = 0.9512 / 1e-3                  # Kf/m: N/A over kg = m/(s^2 A) at the head
IEEJ_TPI = 100000.0                        # 100 kTPI
IEEJ_TP = 0.0254 / IEEJ_TPI                # track pitch (m): 2.54e-7
IEEJ_ARM = 0.0475                          # pivot-to-head length (m): units only
IEEJ_MODES = modal_table([[4100, 0.02, -1.0], [8200, 0.02, 1.0], [12300, 0.02, -1.0], [16400, 0.02, 1.0],
                          [3000, 0.005, 0.01], [5000, 0.001, 0.03]])
IEEJ_SPRING = (90.0, 0.5)
IEEJ_TD = 10e-6
IEEJ_CONFIG = f"[drive]\ntpi = {IEEJ_TPI!r}\narm_length_m = {IEEJ_ARM!r}\nsampling_hz = 26400.0\nmultirate = 2\n"


def _write(path, text: str):
    path.write_text(text)
    return path


def frequency_response(A, B, C, delay: float, f_hz) -> np.ndarray:
    """``C (j w I - A)^-1 B e^{-j w Td}`` at ``f_hz``, by one linear solve per frequency."""
    s = 2j * np.pi * np.asarray(f_hz)
    n = A.shape[0]
    M = s[:, None, None] * np.eye(n)[None] - A[None].astype(complex)
    x = np.linalg.solve(M, np.broadcast_to(B.astype(complex), (len(s), n, 1)))
    return (C @ x)[:, 0, 0] * np.exp(-s * delay)


def with_noise(H: np.ndarray, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    e = (rng.standard_normal(H.shape) + 1j * rng.standard_normal(H.shape)) / math.sqrt(2.0)
    return H * (1.0 + NOISE * e)


def write_csv(path, f_hz, H) -> None:
    rows = ["frequency_hz,real,imag"] + [
        f"{float(f)!r},{float(h.real)!r},{float(h.imag)!r}" for f, h in zip(f_hz, H, strict=True)
    ]
    path.write_text("\n".join(rows) + "\n")


class Drive:
    """A test drive: its true table, noise-free and measured response (tracks/A), the fit."""

    def __init__(self, tmp, name, kf, modes, spring, delay, tpi, arm, seed, config_text=None):
        self.kf, self.modes, self.spring, self.delay = kf, sorted(modes, key=lambda m: m.frequency_hz), spring, delay
        self.track = track_pitch_rad(tpi, arm)
        A, B, C = modal_state_space(kf, modes, *spring)
        self.true_tracks = frequency_response(A, B, C, delay, F_HZ) / self.track
        self.csv = tmp / f"{name}.csv"
        write_csv(self.csv, F_HZ, with_noise(self.true_tracks, seed))
        self.config = None
        if config_text is not None:
            self.config = tmp / f"{name}.toml"
            self.config.write_text(config_text)
        f, H = read_frf(self.csv)
        self.fit = fit_modal(f, H * self.track)


@pytest.fixture(scope="module")
def preset(tmp_path_factory):
    d = DriveModel.from_config(default_config())
    assert d.modes == DEFAULT_MODES and d.vcm_gain == 1e4 and d.delay_s == 20e-6 and d.spring_hz == 0.0
    tmp = tmp_path_factory.mktemp("preset")
    drive = Drive(tmp, "preset", d.vcm_gain, d.modes, (0.0, 0.0), d.delay_s, d.tpi, d.arm_length_m, seed=2005)
    # the preset's own state space gives the same response as the modal table used here
    A, B, C = d.linear_model()
    assert np.allclose(frequency_response(A, B, C, d.delay_s, F_HZ) / d.track_rad, drive.true_tracks, rtol=1e-12)
    return drive


@pytest.fixture(scope="module")
def ieej(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("ieej")
    return Drive(tmp, "ieej", IEEJ_KF_M / IEEJ_ARM, IEEJ_MODES, IEEJ_SPRING, IEEJ_TD, IEEJ_TPI, IEEJ_ARM, seed=2007,
                 config_text=IEEJ_CONFIG)


DRIVES = ["preset", "ieej"]


def test_benchmark_reference_values():
    assert IEEJ_KF_M / IEEJ_TP == pytest.approx(3.745e9, rel=2e-4)    # Kp, tracks/(s^2 A)
    assert 7200 / 60 * 220 == 26400                                    # sampling (Hz)
    assert IEEJ_TP == pytest.approx(2.54e-7, rel=1e-12)
    cfg = load_config(None).with_overrides(drive={"tpi": IEEJ_TPI, "arm_length_m": IEEJ_ARM})
    assert DriveModel.from_config(cfg).track_rad == pytest.approx(IEEJ_TP / IEEJ_ARM)


@pytest.mark.parametrize("name", DRIVES)
def test_fit_reproduces_the_response(name, request):
    d = request.getfixturevalue(name)
    r = d.fit
    # against the data (what the fit can know): the criterion
    assert r.meets_criterion
    assert r.max_mag_error_db <= CRITERION_DB and r.max_phase_error_deg <= CRITERION_DEG
    assert r.rms_error == pytest.approx(NOISE, rel=0.05)         # what is left is the noise
    # against the noise-free response: a tenth of the criterion
    q = r.response(F_HZ) / d.track / d.true_tracks
    assert np.max(np.abs(20 * np.log10(np.abs(q)))) <= 0.1
    assert np.max(np.abs(np.degrees(np.angle(q)))) <= 1.0
    assert r.band_hz == (F_HZ[0], F_HZ[-1]) and r.n_points == len(F_HZ)
    assert r.noise_level == pytest.approx(NOISE, rel=0.05)


def _close(value, true, rel, sd, k=5.0) -> bool:
    return abs(value - true) <= rel * abs(true) and abs(value - true) <= k * sd


@pytest.mark.parametrize("name", DRIVES)
def test_fit_recovers_the_table(name, request):
    d = request.getfixturevalue(name)
    r = d.fit
    assert len(r.modes) == len(d.modes)
    for m, t, (sf, sz, sk) in zip(r.modes, d.modes, r.mode_std, strict=True):
        assert _close(m.frequency_hz, t.frequency_hz, 0.01, sf), (m, t, sf)
        assert _close(m.damping, t.damping, 0.05, sz), (m, t, sz)
        assert _close(m.gain, t.gain, 0.05, sk), (m, t, sk)
    assert _close(r.vcm_gain, d.kf, 0.01, r.vcm_gain_std), (r.vcm_gain, d.kf, r.vcm_gain_std)
    assert _close(r.delay_s, d.delay, 0.01, r.delay_std_s), (r.delay_s, r.delay_std_s)
    if d.spring[0] > 0:
        assert r.has_spring
        assert _close(r.spring_hz, d.spring[0], 0.01, r.spring_std[0])
        assert _close(r.spring_damping, d.spring[1], 0.05, r.spring_std[1])
    else:
        assert not r.has_spring and r.spring_hz == 0.0


@pytest.mark.parametrize("name", DRIVES)
def test_the_fragment_loads_and_gives_back_the_fit(name, request, tmp_path):
    d = request.getfixturevalue(name)
    r = d.fit
    text = fit_toml(r, tpi=1e5, arm_length_m=0.05)
    assert "[drive]\n# units: rad of pivot angle, tracks converted with this track pitch\ntpi = 100000.0\n" \
           "arm_length_m = 0.05\n" in text
    assert DriveModel.from_config(load_config(_write(tmp_path / "alone.toml", text))).track_rad == \
        pytest.approx(track_pitch_rad(1e5, 0.05), rel=1e-15)  # the track pitch of the conversion, not the preset's
    path = tmp_path / "fitted.toml"
    path.write_text(text)
    drive = DriveModel.from_config(load_config(path))
    assert ("spring_hz" in text) == r.has_spring
    assert len(drive.modes) == len(r.modes) and drive.delay_s == pytest.approx(r.delay_s, rel=1e-9)
    A, B, C = drive.linear_model()
    H = frequency_response(A, B, C, drive.delay_s, F_HZ)
    assert np.max(np.abs(H / r.response(F_HZ) - 1)) < 1e-6     # 10 significant digits printed
    # converted with the drive's own tpi and arm, the rest of its [drive] table after the fragment
    if d.config is not None:
        own = fit_toml(r, tpi=IEEJ_TPI, arm_length_m=IEEJ_ARM)
        rest = [line for line in IEEJ_CONFIG.splitlines()[1:] if not line.startswith(("tpi", "arm_length_m"))]
        path.write_text(own + "".join(line + "\n" for line in rest))
        drive = DriveModel.from_config(load_config(path))
        H = frequency_response(*drive.linear_model(), drive.delay_s, F_HZ) / drive.track_rad
        assert np.max(np.abs(H / d.true_tracks - 1)) < 0.02


def _one_error_line(capsys) -> str:
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    return err


def test_cli_json_and_plot(ieej, capsys, tmp_path):
    png = tmp_path / "fit.png"
    assert main(["fit", str(ieej.csv), "--config", str(ieej.config), "--json", "--plot", str(png)]) == 0
    out, err = capsys.readouterr()
    assert err == "" and out.count("\n") == 1
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    obj = json.loads(out)
    for key in ("vcm_gain", "modes", "delay_s", "spring_hz", "spring_damping", "max_mag_error_db",
                "max_phase_error_deg", "band_hz", "toml"):
        assert key in obj, key
    # the command fits what fit_modal fits (the file read, tracks converted with the config's tpi and arm)
    r = ieej.fit
    assert obj["vcm_gain"] == pytest.approx(r.vcm_gain, rel=1e-9)
    assert np.allclose(obj["modes"], [[m.frequency_hz, m.damping, m.gain] for m in r.modes], rtol=1e-9, atol=0)
    assert obj["spring_hz"] == pytest.approx(r.spring_hz, rel=1e-9)
    assert obj["band_hz"] == [10.0, 20000.0] and obj["max_mag_error_db"] <= 1.0 and obj["meets_criterion"]
    assert obj["tpi"] == pytest.approx(1e5) and obj["arm_length_m"] == IEEJ_ARM
    assert len(obj["std_errors"]["modes"]) == len(obj["modes"])
    drive = tomllib.loads(obj["toml"])["drive"]
    assert drive["vcm_gain"] == pytest.approx(r.vcm_gain, rel=1e-9) and len(drive["modes"]) == 6
    # the output alone is the fitted drive, its track pitch (the config's, not the preset's) included
    assert drive["tpi"] == obj["tpi"] and drive["arm_length_m"] == obj["arm_length_m"]
    fitted, given = tmp_path / "fitted.toml", load_config(ieej.config)
    fitted.write_text(obj["toml"])
    assert load_config(fitted).drive.tpi == given.drive.tpi and load_config(fitted).drive.arm_length_m == IEEJ_ARM


def _small(tmp_path, spring=(0.0, 0.0), modes=(), name="small.csv", n=400):
    f = np.geomspace(10.0, 10000.0, n)
    A, B, C = modal_state_space(1e4, list(modes), *spring)
    H = with_noise(frequency_response(A, B, C, 20e-6, f) / track_pitch_rad(76200.0, 0.0475), seed=1)
    path = tmp_path / name
    write_csv(path, f, H)
    return path


def test_rigid_body_gives_an_empty_table_not_the_preset(tmp_path, capsys):
    path = _small(tmp_path)
    assert main(["fit", str(path)]) == 0
    out = capsys.readouterr().out
    assert "modes = []" in out and "spring_hz" not in out
    p = tmp_path / "rigid.toml"
    p.write_text(out)
    drive = DriveModel.from_config(load_config(p))
    assert drive.modes == () and drive.spring_hz == 0.0           # not DEFAULT_MODES
    assert drive.vcm_gain == pytest.approx(1e4, rel=0.01) and drive.delay_s == pytest.approx(20e-6, rel=0.01)


def test_a_spring_alone_is_found(tmp_path):
    f, H = read_frf(_small(tmp_path, spring=(60.0, 0.3)))
    r = fit_modal(f, H * track_pitch_rad(76200.0, 0.0475))
    assert r.modes == () and r.has_spring and r.meets_criterion
    assert r.spring_hz == pytest.approx(60.0, rel=0.01) and r.spring_damping == pytest.approx(0.3, rel=0.05)


def test_cli_text_is_a_loadable_configuration(tmp_path, capsys):
    path = _small(tmp_path, modes=DEFAULT_MODES[:1] + DEFAULT_MODES[2:3])   # 4.1 and 8.2 kHz, narrow
    assert main(["fit", str(path)]) == 0
    out, err = capsys.readouterr()
    assert err == ""
    assert "criterion 1 dB / 5 deg: met" in out and "+-" in out      # the quality, the standard errors
    assert set(tomllib.loads(out)) == {"drive"}
    assert set(tomllib.loads(out)["drive"]) == {"vcm_gain", "delay_s", "modes", "tpi", "arm_length_m"}
    assert tomllib.loads(out)["drive"]["tpi"] == default_config().drive.tpi  # (no --config: the preset's)
    p = tmp_path / "drive.toml"
    p.write_text(out)
    drive = DriveModel.from_config(load_config(p))
    f, H = read_frf(path)
    r = fit_modal(f, H * track_pitch_rad(76200.0, 0.0475))
    assert [m.frequency_hz for m in drive.modes] == pytest.approx([4100, 8200], rel=0.01)
    assert [m.frequency_hz for m in drive.modes] == pytest.approx([m.frequency_hz for m in r.modes], rel=1e-9)


def test_modes_and_band_options(tmp_path, capsys):
    path = _small(tmp_path, modes=DEFAULT_MODES[:1] + DEFAULT_MODES[2:3])
    # fewer than the data need: exactly that many, and a warning that the criterion is missed
    assert main(["fit", str(path), "--modes", "1", "--json"]) == 0
    out, err = capsys.readouterr()
    one = json.loads(out)
    assert len(one["modes"]) == 1 and not one["meets_criterion"]
    assert err.startswith("vsme fit: warning: the fit misses the 1 dB / 5 deg criterion") and err.count("\n") == 1
    # a band holding one of them
    assert main(["fit", str(path), "--band", "1000", "6000", "--json"]) == 0
    band = json.loads(capsys.readouterr().out)
    assert band["band_hz"] == [1000.0, 6000.0] and band["n_points"] < 400
    assert band["modes"][0][0] == pytest.approx(4100, rel=0.01) and band["meets_criterion"]


def _csv(tmp_path, text, name="bad.csv"):
    p = tmp_path / name
    p.write_text(text)
    return str(p)


def _rows(n, f=lambda i: 10.0 * (i + 1), re="1.0", im="0.5"):
    return "frequency_hz,real,imag\n" + "".join(f"{f(i)},{re},{im}\n" for i in range(n))


@pytest.mark.parametrize("content, words", [
    ("frequency,real,imag\n" + _rows(30).split("\n", 1)[1], "expected the header frequency_hz,real,imag"),
    ("", "is empty"),
    (_rows(30, re="abc"), "real 'abc' is not a number"),
    (_rows(30, im="nan"), "imag must be finite"),
    (_rows(30, re="inf"), "real must be finite"),
    (_rows(30, re="1e400"), "real must be finite"),
    (_rows(MIN_POINTS - 1), f"a fit needs at least {MIN_POINTS}"),
    (_rows(30, f=lambda i: 10.0 * (30 - i)), "frequencies must increase"),
    (_rows(30, f=lambda i: 10.0 * (i + 1) if i != 5 else 50.0), "frequencies must increase, 50 follows 50"),
    (_rows(30, f=lambda i: 10.0 * i), "frequency_hz must be > 0"),
    (_rows(30, re="0", im="0"), "the response is 0"),
    ("frequency_hz,real,imag\n" + "".join(f"{i + 1},1\n" for i in range(30)), "expected 3 comma-separated"),
])
def test_bad_files_are_refused(tmp_path, capsys, content, words):
    assert main(["fit", _csv(tmp_path, content)]) == 2
    err = _one_error_line(capsys)
    assert err.startswith("vsme fit: error: FRF: ") and words in err, err


def test_bad_files_name_the_line(tmp_path, capsys):
    text = _rows(30).replace("60.0,1.0,0.5", "60.0,1.0,x")
    assert main(["fit", _csv(tmp_path, text)]) == 2
    assert "line 7: imag 'x' is not a number" in _one_error_line(capsys)


@pytest.mark.parametrize("extra, option, words", [
    (["--band", "5000", "2000"], "--band", "0 < F1 < F2"),
    (["--band", "0", "2000"], "--band", "0 < F1 < F2"),
    (["--band", "nan", "2000"], "--band", "finite"),
    (["--band", "1", "2000"], "--band", "outside the data"),
    (["--band", "20", "20000"], "--band", "outside the data"),
    (["--band", "100", "102"], "--band", f"a fit needs at least {MIN_POINTS}"),
    (["--modes", "-1"], "--modes", "must be 0.."),
    (["--modes", str(MAX_MODES + 1)], "--modes", "must be 0.."),
    (["--modes", "10"], "--modes", "only 0 resonances could be fitted"),
    (["--plot", "no-such-dir/x.png"], "--plot", "does not exist"),
    (["--plot", "fit.jpg"], "--plot", "must name a .png file"),
    (["--config", "no-such.toml"], "--config", "file not found"),
])
def test_bad_options_are_refused(tmp_path, capsys, monkeypatch, extra, option, words):
    monkeypatch.chdir(tmp_path)
    path = _small(tmp_path, n=200)
    assert main(["fit", str(path), *extra]) == 2
    err = _one_error_line(capsys)
    assert err.startswith(f"vsme fit: error: {option}: ") and words in err, err


def test_missing_file_and_too_many_modes_for_the_points(tmp_path, capsys):
    assert main(["fit", str(tmp_path / "nope.csv")]) == 2
    assert _one_error_line(capsys).startswith("vsme fit: error: FRF: file not found")
    assert main(["fit", _csv(tmp_path, _rows(30, re="-1.0", im="0.0")), "--modes", "9"]) == 2
    assert "9 resonances need at least 31 points; the band holds 30" in _one_error_line(capsys)


def test_a_response_in_other_units_fits_in_those_units(tmp_path, capsys):
    # a response 1e6 times larger (another input unit): K_f = 1e10 rad/(s^2 A), inside the
    # 1 to 1e12 the drive accepts (issue 20: bounds by ratio, not by the preset's units);
    # the fitted gain carries the factor and the delay does not change
    f, H = read_frf(_small(tmp_path))
    write_csv(tmp_path / "big.csv", f, H * 1e6)
    assert main(["fit", str(tmp_path / "big.csv")]) == 0
    p = tmp_path / "big.toml"
    p.write_text(capsys.readouterr().out)
    drive = DriveModel.from_config(load_config(p))
    assert drive.vcm_gain == pytest.approx(1e10, rel=0.01) and drive.delay_s == pytest.approx(20e-6, rel=0.01)


def test_a_response_of_the_wrong_sign_is_refused(tmp_path, capsys):
    f, H = read_frf(_small(tmp_path))
    write_csv(tmp_path / "neg.csv", f, -H)
    assert main(["fit", str(tmp_path / "neg.csv")]) == 2
    assert "FRF: the rigid body's gain comes out negative" in _one_error_line(capsys)


def test_python_api_errors_name_the_parameter():
    f = np.geomspace(10, 1e4, 50)
    H = -1e4 / (2 * np.pi * f) ** 2 + 0j
    with pytest.raises(ParameterError, match="^n_modes: "):
        fit_modal(f, H, n_modes=-1)
    with pytest.raises(ParameterError, match="^band_hz: "):
        fit_modal(f, H, band_hz=(100.0, 50.0))
    with pytest.raises(ParameterError, match="^f_hz: "):
        fit_modal(f[::-1], H)
    with pytest.raises(ParameterError, match="^H: "):
        fit_modal(f, H[:-1])
    with pytest.raises(ParameterError, match="^H: "):
        fit_modal(f, np.where(f > 100, H, np.nan))
    with pytest.raises(ConfigError, match="^FRF: "):
        read_frf("/no/such/file.csv")


def test_a_measured_response_to_settling_seeks_and_a_campaign(ieej, tmp_path, capsys):
    """Issue 8, done-when: a drive given as a measured frequency response (NSS v1 with 1 %
    noise, module docstring) through ``vsme fit``, then the automatic design of
    ``examples/nss.toml`` on the fitted table: a stable drive loop that meets the
    ``[analysis]`` margins, margins within a degree and a tenth of a dB of those on
    the true table, seeks of 1, 10 and 100 tracks that settle, and a small campaign."""
    from pathlib import Path

    from vsme import SeekSystem
    from vsme.campaign.runner import run_campaign
    from vsme.design.loop import drive_margins
    from vsme.simulate.seeks import SeekSpec, simulate_seeks

    assert main(["fit", str(ieej.csv), "--config", str(ieej.config)]) == 0
    fitted = tomllib.loads(capsys.readouterr().out)["drive"]
    example = tomllib.loads((Path(__file__).resolve().parents[1] / "examples" / "nss.toml").read_text())
    data = {**example, "drive": {**example["drive"], **fitted}}  # the example's drive keys, the fitted plant
    assert data["drive"]["modes"] != example["drive"]["modes"]
    path = tmp_path / "fitted-nss.toml"
    path.write_text("".join(f"[{sec}]\n" + "".join(f"{k} = {json.dumps(v)}\n" for k, v in kv.items()) + "\n"
                            for sec, kv in data.items()))
    cfg = load_config(path)
    s = SeekSystem.from_config(cfg)
    true = SeekSystem.from_config(load_config(Path(__file__).resolve().parents[1] / "examples" / "nss.toml"))
    for est in ("vsme", "conventional"):
        m = drive_margins(s.design, s.drive, est, 1.0)
        assert m.stable and m.nyquist_agrees
        assert m.min_phase_margin_deg >= cfg.analysis.min_phase_margin_deg
        assert m.gain_margin_db >= cfg.analysis.min_gain_margin_db
        t = drive_margins(true.design, true.drive, est, 1.0)
        assert abs(m.min_phase_margin_deg - t.min_phase_margin_deg) < 1.0
        assert abs(m.gain_margin_db - t.gain_margin_db) < 0.1
    res = simulate_seeks(SeekSpec([1.0, -10.0, 100.0], 1.0, 1.0, 1.0, [0, 1, 2]), s, seed=0).metrics
    assert np.all(res["status"] == 0) and np.all(np.abs(res["final_error_tracks"]) < s.settings.settle_window_tracks)
    camp = cfg.with_overrides(population={"distance": "log_uniform", "distance_max_tracks": 100.0})
    out = run_campaign(camp, seeks=24, seed=3, out=tmp_path / "campaign", workers=1, chunk_size=12, progress=False)
    assert out.summary["seeks"] == 24 and out.summary["status"]["diverged"] == 0
