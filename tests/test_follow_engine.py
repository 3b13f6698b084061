"""Track following on the seek engine (:mod:`vsme.simulate.follow_engine`).

The seek engine and the exact lifted linear loop run the same disturbance sequences.
With the nonlinear parts switched off (exact converters, no pivot friction) they are
the same loop, up to the engine sampling the continuous error at the control updates
instead of the plant steps and the torque's fractional delay: their records agree to
1 %. Switched on, the quantisers cost what the budget's ``quantisers`` row says, and
the discontinuous term of Eq. 41 is in the loop.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from vsme import ConfigError
from vsme.config import load_config
from vsme.config.loader import default_config
from vsme.simulate.follow import run_follow
from vsme.simulate.follow_system import FollowSystem

ROOT = Path(__file__).resolve().parents[1]
#: A published drive that is not the default: the IEEJ / NSS HDD benchmark ver. 1.0's
#: single-stage plant (M. Hirata, T. Hara, 2007; examples/nss.toml cites its source).
NSS = ROOT / "examples" / "nss.toml"
_LINEAR = {"drive": {"friction": False, "dac_bits": 32, "adc_bits": 32}}


def _pair(cfg, estimator="conventional", law=None, records=3):
    out = {}
    for eng in ("linear", "seek"):
        fs = FollowSystem.from_config(cfg.with_overrides(follow={"engine": eng, "records": records}),
                                      estimator=estimator, law=law)
        assert fs.engine == eng
        (out[eng],) = run_follow(fs, budget=False)
    return out["linear"], out["seek"]


@pytest.mark.parametrize("source", ["default", "nss"])
def test_the_seek_engine_is_the_linear_loop_when_nothing_is_nonlinear(source):
    """Exact converters, no friction: every record's 3-sigma within 1 % of the linear loop's."""
    cfg = default_config() if source == "default" else load_config(NSS)
    lin, seek = _pair(cfg.with_overrides(**_LINEAR))
    assert lin.status == seek.status == "ok"
    for a, b in zip(lin.record_three_sigma_pct, seek.record_three_sigma_pct, strict=True):
        assert b == pytest.approx(a, rel=0.01)
    assert seek.three_sigma_pes_pct == pytest.approx(lin.three_sigma_pes_pct, rel=0.01)
    assert seek.rms_current_a == pytest.approx(lin.rms_current_a, rel=0.02)


def test_quantisers_cost_and_the_linear_loop_cannot_see_them():
    """The preset's 12-bit DAC (a step of 0.73 mA against 0.05 mA RMS torque noise): the
    seek engine's 3-sigma is above the linear loop's in every record, the linear loop's
    does not move with the DAC's resolution."""
    cfg = default_config()
    lin, seek = _pair(cfg)
    assert all(b > a for a, b in zip(lin.record_three_sigma_pct, seek.record_three_sigma_pct, strict=True))
    lin32, _ = _pair(cfg.with_overrides(drive={"dac_bits": 32, "adc_bits": 32}))
    assert lin32.record_three_sigma_pct == pytest.approx(lin.record_three_sigma_pct, rel=1e-9)


def test_the_discontinuous_term_is_in_the_loop():
    """Eq. 41 (kappa = g |u|) moves the seek engine's 3-sigma; the linear loop, which has no
    discontinuous term, gives the integral observer's number for every law."""
    cfg = default_config()
    lin_none, seek_none = _pair(cfg, "vsme", "none")
    lin_41, seek_41 = _pair(cfg, "vsme", "eq41")
    assert lin_41.record_three_sigma_pct == pytest.approx(lin_none.record_three_sigma_pct, rel=1e-12)
    assert abs(seek_41.three_sigma_pct / seek_none.three_sigma_pct - 1.0) > 1e-3


def test_a_saturating_record_is_not_ok():
    """A torque disturbance beyond the DAC's full scale: the engine clips, the record is
    ``saturated`` (the linear loop, which cannot clip, says the same from its inputs)."""
    cfg = default_config().with_overrides(drive={"dac_full_scale_a": 0.002})
    for eng in ("seek", "linear"):
        fs = FollowSystem.from_config(cfg.with_overrides(follow={"engine": eng, "records": 1}))
        (r,) = run_follow(fs, budget=False)
        assert r.status == "saturated", eng
        assert r.as_dict()["three_sigma_pct"] is None


def test_a_diverging_record_is_not_ok():
    """Three times the nominal VCM gain is beyond the design's gain margin: the record
    diverges on both engines and gives no 3-sigma."""
    cfg = default_config().with_overrides(cases={"names": ["x3"], "gain_factor": [3.0]})
    for eng in ("seek", "linear"):
        fs = FollowSystem.from_config(cfg.with_overrides(follow={"engine": eng, "records": 1}))
        (r,) = run_follow(fs, budget=False)
        assert r.status == "diverged", eng
        d = r.as_dict()
        assert d["three_sigma_pct"] is None and d["three_sigma_pes_pct"] is None


def test_seek_engine_refuses_what_it_cannot_run():
    """Dual stage (the benchmark): auto falls back to the linear loop, seek is an error
    naming the key."""
    bench = load_config(ROOT / "examples" / "ieej-benchmark.toml")
    assert FollowSystem.from_config(bench).engine == "linear"
    with pytest.raises(ConfigError) as e:
        FollowSystem.from_config(bench.with_overrides(follow={"engine": "seek"}))
    assert e.value.name == "follow.engine" and "secondary" in str(e.value)


def test_records_do_not_depend_on_the_cases_run_with_them():
    """A record's numbers depend on (seed, record, source, step) only."""
    cfg = default_config().with_overrides(cases={"names": ["a", "b"], "gain_factor": [1.0, 0.8]},
                                          follow={"records": 2})
    fs = FollowSystem.from_config(cfg)
    both = run_follow(fs, budget=False)
    (second,) = run_follow(fs, [2], budget=False)
    assert np.array_equal(both[1].record_three_sigma_pct, second.record_three_sigma_pct)
    assert both[0].record_three_sigma_pct != both[1].record_three_sigma_pct


@pytest.mark.parametrize("engine", ["linear", "seek"])
def test_sensitivity_measured_from_the_records(engine):
    """The sensitivity measured from the records (the PES against its measurement-side
    input, scipy.signal.csd / welch, where their coherence is at least 0.5) is the linear
    loop's |S| = |1 / (1 + L)|: within 1 dB in 90 % of the bins on both engines (the seek
    engine's quantisers and friction barely move it), and the hump (the peak of |S|)
    within 0.5 dB."""
    fs = FollowSystem.from_config(default_config().with_overrides(follow={"engine": engine, "records": 8}),
                                  estimator="vsme", law="none")
    (r,) = run_follow(fs, budget=False, spectrum=True)
    sp = r.spectrum
    m = np.asarray(sp["sensitivity_measured_db"])
    a = np.asarray(sp["sensitivity_analytic_db"])
    assert m.size > 300 and np.min(sp["sensitivity_f_hz"]) < 1000.0
    assert np.percentile(np.abs(m - a), 90) < 1.0
    assert abs(m.max() - a.max()) < 0.5
