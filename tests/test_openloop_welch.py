"""The Welch loop estimate of Fig. 4 against the analytic frame-rate loop.

For a linear configuration (rigid body only, no friction, no quantisation, no noise,
no delay, no discontinuous term: ``law = none``) the simulated loop *is* the lifted
linear loop of :func:`vsme.design.analysis.to_statespace` (``"loop"``), so the
estimate ``L = -S_ey / S_ee`` must match it wherever the coherence is high.

Stated tolerance (2 s record, 1024-frame Hann segments, 58 averages): over every Welch
bin with coherence > 0.9, magnitude within 2 dB and phase within 5 deg, RMS over those
bins within 0.2 dB and 1 deg (the largest residuals sit at the low edge of the band,
where ``|L|`` falls by 40 dB/decade and a segment leaks); over bins with coherence >
0.99, within 0.3 dB and 2 deg (margins set from six seeds: worst 1.8 dB, 3.4 deg,
0.28 dB, 1.45 deg). The coherent band must reach from below 300 Hz to the
Nyquist frequency. Crossover and margins from the estimate agree with
python-control's ``stability_margins`` of the analytic loop within 1 %, 1 deg, 0.3 dB.

A disturbance entering the plant (torque noise) biases ``-S_ey/S_ee`` where it is
comparable to the excitation's effect; the coherence drops there. Near coherence 0.9
the bias can still reach about 10 deg (not covered by the coherence alone), so that
case is checked at coherence > 0.99, within 0.3 dB and 3 deg.
"""

from __future__ import annotations

import numpy as np
import pytest
from _helpers import preset_drive

from vsme._errors import ParameterError
from vsme.config.loader import default_config
from vsme.design.analysis import to_statespace
from vsme.design.core import design
from vsme.experiments.openloop import (
    analytic_margins,
    compare,
    drive_loop,
    identify_loop,
    margins_from_response,
    response,
    welch_loop,
)
from vsme.simulate.system import SeekSystem

COH = 0.9


@pytest.fixture(scope="module")
def setup():
    cfg = default_config()
    d = design(cfg)
    lin = preset_drive(friction=None, modes=(), delay_s=0.0, dac_bits=32, adc_bits=32, pes_noise_tracks=0.0,
                     torque_noise_a=0.0)
    return cfg, d, lin


def _identify(cfg, d, drive, seconds=2.0, law="none"):
    system = SeekSystem.from_config(cfg, law=law).replace(design=d, drive=drive)
    return identify_loop(system, record_s=seconds, excitation_tracks=0.05, nperseg=1024, seed=3)[0]


def test_drive_loop_of_a_rigid_body_is_the_design_loop(setup) -> None:
    _, d, lin = setup
    f = np.geomspace(10, 7400, 300)
    a = response(drive_loop(d, lin), f)
    b = response(to_statespace(d, "loop"), f)
    np.testing.assert_allclose(a, b, rtol=1e-8)


def test_linear_configuration_matches_analytic_loop(setup) -> None:
    cfg, d, lin = setup
    est = _identify(cfg, d, lin)
    L = to_statespace(d, "loop")
    ref = response(L, est.f_hz)
    c = compare(est, ref, COH)
    assert c["bins"] > 400
    assert c["band_hz"][0] < 300.0 and c["band_hz"][1] == pytest.approx(7500.0)
    assert c["max_mag_db"] <= 2.0
    assert c["max_phase_deg"] <= 5.0
    assert c["rms_mag_db"] <= 0.2 and c["rms_phase_deg"] <= 1.0
    c99 = compare(est, ref, 0.99)
    assert c99["max_mag_db"] <= 0.3 and c99["max_phase_deg"] <= 2.0
    m_est = margins_from_response(est.f_hz, est.L, est.coherence > COH)
    m_ref = analytic_margins(L)
    assert m_est["crossover_hz"] == pytest.approx(m_ref["crossover_hz"], rel=0.01)
    assert m_est["phase_margin_deg"] == pytest.approx(m_ref["phase_margin_deg"], abs=1.0)
    assert m_est["gain_margin_db"] == pytest.approx(m_ref["gain_margin_db"], abs=0.3)


def test_pes_noise_does_not_bias_the_estimate(setup) -> None:
    """Noise at the measurement is part of what the controller sees (e), so the e -> y
    estimate stays unbiased; only coherence-limited bins are compared."""
    cfg, d, lin = setup
    est = _identify(cfg, d, lin.replace(pes_noise_tracks=0.01, adc_bits=14))
    c = compare(est, response(to_statespace(d, "loop"), est.f_hz), COH)
    assert c["bins"] > 400 and c["max_mag_db"] <= 2.0 and c["max_phase_deg"] <= 5.0
    assert c["rms_mag_db"] <= 0.2 and c["rms_phase_deg"] <= 1.0


def test_plant_disturbance_is_flagged_by_the_coherence(setup) -> None:
    """Torque noise enters y directly and biases -S_ey/S_ee toward -1 at low
    frequency; the coherence drops there, and the coherent bins still match."""
    cfg, d, lin = setup
    est = _identify(cfg, d, lin.replace(torque_noise_a=5e-4))
    ref = response(to_statespace(d, "loop"), est.f_hz)
    low = (est.f_hz > 10) & (est.f_hz < 100)
    assert np.all(est.coherence[low] < COH)
    assert np.median(np.abs(20 * np.log10(np.abs(est.L[low] / ref[low])))) > 6.0
    c = compare(est, ref, 0.99)
    assert c["bins"] > 100 and c["max_mag_db"] <= 0.3 and c["max_phase_deg"] <= 3.0


def test_margins_from_response_on_a_dense_analytic_grid(setup) -> None:
    _, d, _ = setup
    L = to_statespace(d, "loop")
    f = np.geomspace(1.0, 7500.0, 8000)
    m = margins_from_response(f, response(L, f))
    ref = analytic_margins(L)
    assert m["crossover_hz"] == pytest.approx(ref["crossover_hz"], rel=1e-3)
    assert m["phase_margin_deg"] == pytest.approx(ref["phase_margin_deg"], abs=0.05)
    assert m["gain_margin_db"] == pytest.approx(ref["gain_margin_db"], abs=0.05)
    assert m["phase_crossover_hz"] == pytest.approx(ref["phase_crossover_hz"], rel=1e-3)


def test_a_resonance_crossing_near_plus_one_is_no_negative_phase_margin() -> None:
    # |L| falls through 1 at 100 Hz with the phase at -139.3 deg (a margin of 40.7 deg), and a
    # resonance touches 1 again at 1 kHz with the phase wound past a full turn (+5.7 deg, L near
    # +1, 174.3 deg from -1): the smallest margin is the crossover's, as the verdict's rule says
    f = np.array([50.0, 200.0, 900.0, 1100.0])
    mag = np.array([2.0, 0.5, 0.5, 2.0])
    ph = np.radians([-139.3, -139.3, 5.7, 5.7])
    m = margins_from_response(f, mag * np.exp(1j * ph))
    assert m["crossover_hz"] == pytest.approx(100.0)
    assert m["phase_margin_deg"] == pytest.approx(40.7)


def test_the_experiment_and_the_verdict_agree_on_a_drive_with_resonances() -> None:
    """``examples/ieej2.toml`` (the IEEJ benchmark's VCM stage, its resonances above 5 kHz):
    the reproduce experiment's analytic drive loop has the margins of the design verdict,
    which ``vsme design`` prints for it (crossover 990 Hz, PM 40.7 deg, GM 8.31 dB, the
    loop crossing 1 again at 5190 and 5380 Hz)."""
    from pathlib import Path

    from vsme.config.loader import load_config
    from vsme.design.margins import loop_margins
    from vsme.experiments.openloop import _dense, drive_loop

    s = SeekSystem.from_config(load_config(Path(__file__).parents[1] / "examples" / "ieej2.toml"))
    L = drive_loop(s.design, s.drive)
    m = _dense(L, 0.5 / s.design.model.Ts)
    A, B, C, D = (np.asarray(x, dtype=float) for x in (L.A, L.B, L.C, L.D))
    v = loop_margins((A, B, C, D), s.design.model.Ts, A - B @ np.linalg.solve(np.eye(1) + D, C))
    assert len(v.crossings_hz) == 3 and v.stable
    assert m["crossover_hz"] == pytest.approx(v.crossover_hz, rel=1e-5)
    assert m["phase_margin_deg"] == pytest.approx(v.min_phase_margin_deg, abs=0.01)
    assert m["phase_margin_deg"] == pytest.approx(40.7, abs=0.05)
    assert m["gain_margin_db"] == pytest.approx(8.31, abs=0.01)


def test_margins_of_a_response_that_never_crosses() -> None:
    f = np.linspace(1, 100, 50)
    m = margins_from_response(f, 0.5 * np.ones(50, complex))
    assert m == {"crossover_hz": None, "phase_margin_deg": None, "gain_margin_db": None, "phase_crossover_hz": None}


def test_welch_loop_input_checks() -> None:
    with pytest.raises(ParameterError):
        welch_loop(np.zeros(100), np.zeros(99), 15000.0, 64)
    with pytest.raises(ParameterError):
        welch_loop(np.zeros(100), np.zeros(100), 15000.0, 256)
