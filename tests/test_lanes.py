"""The lane engine against the scalar engine (the reference): every metric of every seek
bit for bit, for both estimators, both laws and every drive option, whatever the batch,
its order, its size against the lane count, and the number of threads; the dispatch; the
packed instructions of the compiled lane kernel; the operation count of the roofline."""

from __future__ import annotations

from collections import Counter

import numba
import numpy as np
import pytest

import vsme
from vsme._simd import LANES
from vsme.simulate.kernel import METRICS
from vsme.simulate.opcount import Counted, controller_ops, count_ops, plant_ops
from vsme.simulate.seeks import ENGINE_ENV, LANE_SEEKS_PER_THREAD, SeekSpec, simulate_seeks
from vsme.simulate.system import SeekSystem


def _bits(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a).view(np.uint8)


def assert_identical(a: dict, b: dict) -> None:
    """Every metric equal bit for bit (signed zeros and NaN payloads included)."""
    assert set(a) == set(b) == set(METRICS)
    for k in METRICS:
        np.testing.assert_array_equal(_bits(a[k]), _bits(b[k]), err_msg=k)


def batch(n: int = 2 * LANES + 5, seed: int = 0, lo: float = 0.3, hi: float = 3000.0,
          duration_s: float | None = None) -> SeekSpec:
    """Seeks of very different lengths (log-uniform distances both ways), gains,
    friction and noise levels, and scattered seek ids."""
    rng = np.random.default_rng(seed)
    d = np.exp(rng.uniform(np.log(lo), np.log(hi), n)) * rng.choice([-1.0, 1.0], n)
    return SeekSpec(d, rng.uniform(0.6, 1.4, n), rng.uniform(0.0, 3.0, n), rng.uniform(0.0, 2.0, n),
                    rng.integers(0, 2**40, n).astype(np.uint64), None if duration_s is None else np.full(n, duration_s))


def both(spec: SeekSpec, system: SeekSystem, seed: int = 7) -> tuple[dict, dict]:
    lanes = simulate_seeks(spec, system, seed=seed, engine="lanes")
    scalar = simulate_seeks(spec, system, seed=seed, engine="scalar")
    assert lanes.engine == "lanes" and scalar.engine == "scalar"
    return lanes.metrics, scalar.metrics


# every drive, controller and discontinuous-term option the engines read
OPTIONS = {
    "default": {},
    "friction off": {"drive": {"friction": False}},
    "rigid body only": {"drive": {"modes": []}},
    "notches": {"notch": {"filters": [[4100.0, -20.0, 0.1], [6400.0, -10.0, 0.2]]}},
    "two periods of delay": {"drive": {"delay_s": 5e-5}},
    "no delay": {"drive": {"delay_s": 0.0}},
    "spring and bias": {"drive": {"spring_hz": 60.0, "spring_damping": 0.2, "bias_current_a": 0.004}},
    "model delay": {"estimator": {"model_delay": True}},
    "disturbance compensation": {"regulator": {"disturbance_compensation": True}},
    "integral options": {"vsm": {"integrate_in_seek": True, "integral_gate_tracks": 0.05,
                                 "initial_value_compensation": True}},
    "release delay": {"vsm": {"integral_release_s": 3e-4, "initial_value_compensation": True}},
    "fine sub-steps": {"seek": {"max_substep_s": 2e-6}},
    "exact quantisers, no noise": {"drive": {"dac_bits": 32, "adc_bits": 32, "pes_noise_tracks": 0.0,
                                             "torque_noise_a": 0.0}},
}


@pytest.mark.parametrize("option", sorted(OPTIONS))
@pytest.mark.parametrize("estimator, law", [("vsme", "eq41"), ("vsme", "eq42"), ("conventional", None)])
def test_lanes_equal_scalar_for_every_option(option, estimator, law):
    cfg = vsme.default_config().with_overrides(**OPTIONS[option])
    system = SeekSystem.from_config(cfg, estimator=estimator, law=law)
    lanes, scalar = both(batch(seed=len(option)), system)
    assert_identical(lanes, scalar)


def test_lanes_equal_scalar_through_every_status():
    """Saturating, diverging and unsettled seeks end mid-batch (diverged ones mid-frame)
    and their lanes are masked and refilled: still identical, statuses 0 to 3 all seen."""
    base = vsme.default_config()
    sat = SeekSystem.from_config(base.with_overrides(drive={"dac_full_scale_a": 0.05}, seek={"current_margin": 1.0}))
    unsettled = SeekSystem.from_config(base.with_overrides(drive={"friction": False, "bias_current_a": 0.01}))
    diverging = unsettled.with_vsm(law="eq42", gamma=2.0, delta_tracks=0.05, sign=-1.0)  # the wrong sign
    seen = set()
    for system, spec in (
        (sat, batch(hi=2000.0, seed=1)),
        (unsettled, batch(hi=20.0, seed=2)),
        (diverging, batch(lo=0.01, hi=1.0, seed=3, duration_s=0.02)),
        (SeekSystem.from_config(base), batch(seed=4)),
    ):
        lanes, scalar = both(spec, system)
        assert_identical(lanes, scalar)
        seen |= set(lanes["status"].tolist())
    assert seen == {0, 1, 2, 3}


def test_vs_only_estimator():
    system = SeekSystem.from_config(estimator="vs_only")
    assert_identical(*both(batch(seed=5), system))


@pytest.mark.parametrize("size", [1, LANES - 1, LANES, LANES + 1, 3 * LANES + 2])
def test_any_batch_size_order_and_thread_count(size):
    """A seek's metrics do not depend on the batch, its order, the lane it lands in or
    the threads: sub-batches and a permutation on the lane engine equal the full batch
    on the scalar engine."""
    system = SeekSystem.from_config()
    spec = batch(n=3 * LANES + 2, seed=11)
    full = simulate_seeks(spec, system, seed=2, engine="scalar").metrics
    rng = np.random.default_rng(size)
    idx = rng.permutation(spec.size)[:size]
    part = simulate_seeks(spec.take(idx), system, seed=2, engine="lanes").metrics
    assert_identical(part, {k: v[idx] for k, v in full.items()})
    old = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one = simulate_seeks(spec.take(idx), system, seed=2, engine="lanes").metrics
    finally:
        numba.set_num_threads(old)
    assert_identical(one, part)


def test_seeks_of_very_different_lengths_share_a_block():
    """One long seek among many short ones: lanes refill around it, idle at the end."""
    system = SeekSystem.from_config()
    spec = SeekSpec(np.r_[0.5 * np.ones(40), 20000.0, 1.0 * np.ones(9)], 1.0, 1.0, 1.0, np.arange(50, dtype=np.uint64),
                    duration_s=np.r_[np.full(40, 0.007), 0.06, np.full(9, 0.012)])
    assert_identical(*both(spec, system))


def test_auto_dispatch_and_the_scalar_fallbacks(monkeypatch):
    system = SeekSystem.from_config()
    small = LANE_SEEKS_PER_THREAD * numba.get_num_threads()
    assert simulate_seeks(SeekSpec.uniform(8.0, small - 1, duration_s=0.01), system).engine == "scalar"
    spec = SeekSpec.uniform(8.0, small, duration_s=0.01)
    assert simulate_seeks(spec, system).engine == "lanes"
    # the one seek loop records trajectories and takes tabulated references and excitations
    # on the lanes as on one lane
    rec = simulate_seeks(spec, system, record=[1])
    assert rec.engine == "lanes" and 1 in rec.trajectories
    assert_identical(rec.metrics, simulate_seeks(spec, system).metrics)
    n_upd = int(round(0.01 / system.design.model.Tm))
    assert simulate_seeks(spec, system, excitation_u=np.zeros(n_upd)).engine == "lanes"
    assert simulate_seeks(spec, system, reference=np.zeros((n_upd + 1, 2))).engine == "lanes"
    with pytest.raises(vsme.ParameterError, match="engine"):
        simulate_seeks(spec, system, engine="gpu")
    monkeypatch.setenv(ENGINE_ENV, "scalar")
    assert simulate_seeks(spec, system).engine == "scalar"
    assert simulate_seeks(spec, system, engine="lanes").engine == "lanes"
    monkeypatch.setenv(ENGINE_ENV, "simd")
    with pytest.raises(vsme.ParameterError, match=ENGINE_ENV):
        simulate_seeks(spec, system)


def _nss_system() -> SeekSystem:
    """The NSS benchmark drive (M. Hirata, T. Hara, 2007; examples/nss.toml cites its source)."""
    from pathlib import Path

    from vsme.config.loader import load_config

    return SeekSystem.from_config(load_config(Path(__file__).resolve().parents[1] / "examples" / "nss.toml"))


def _same_trajectories(a, b):
    assert a.keys() == b.keys()
    for i in a:
        assert a[i].keys() == b[i].keys()
        for ch in a[i]:
            assert a[i][ch].shape == b[i][ch].shape and np.array_equal(a[i][ch], b[i][ch]), (i, ch)


@pytest.mark.parametrize("preset", ["default", "nss"])
def test_trajectories_references_and_excitations_are_the_same_on_lanes(preset):
    """Everything the scalar engine takes, the lanes take, bit for bit: trajectories of
    seeks recorded anywhere in a batch (one that diverges: its record ends where it did),
    a tabulated reference (tracking) and both excitations, on the default drive and on
    the NSS benchmark drive (examples/nss.toml)."""
    system = SeekSystem.from_config() if preset == "default" else _nss_system()
    spec = batch(n=40, seed=8, hi=300.0)
    rec = [0, 7, 16, 33, 39]
    a, b = (simulate_seeks(spec, system, seed=3, record=rec, engine=e) for e in ("scalar", "lanes"))
    assert (a.engine, b.engine) == ("scalar", "lanes")
    assert_identical(a.metrics, b.metrics)
    _same_trajectories(a.trajectories, b.trajectories)
    # seeks that diverge (the discontinuous term's wrong sign): their records end where they did
    wrong = SeekSystem.from_config(vsme.default_config().with_overrides(
        drive={"friction": False, "bias_current_a": 0.01})).with_vsm(
        law="eq42", gamma=2.0, delta_tracks=0.05, sign=-1.0)
    spec = batch(n=40, seed=3, lo=0.01, hi=1.0, duration_s=0.02)
    ended = np.flatnonzero(simulate_seeks(spec, wrong, seed=3).metrics["status"] == 2)
    assert ended.size >= 2
    rec = [0, *ended[:4].tolist(), 39]
    a, b = (simulate_seeks(spec, wrong, seed=3, record=rec, engine=e) for e in ("scalar", "lanes"))
    assert_identical(a.metrics, b.metrics)
    _same_trajectories(a.trajectories, b.trajectories)
    assert all(a.trajectories[i]["t_s"].size < int(0.02 / wrong.design.model.Tm) for i in ended[:4])
    n_upd = int(np.ceil(0.012 / system.design.model.Ts - 1e-9)) * system.design.model.r
    t = np.arange(n_upd + 1) * system.design.model.Tm
    w = 2 * np.pi * 300.0
    ref = np.c_[0.3 * system.track_rad * np.sin(w * t), 0.3 * system.track_rad * w * np.cos(w * t)]
    rng = np.random.default_rng(5)
    exc_u = 0.01 * rng.standard_normal(n_upd - 10)  # shorter than the record: zero after
    exc_y = 0.02 * system.track_rad * rng.standard_normal(n_upd // system.design.model.r)
    kw = dict(seed=4, record=[0, 5], reference=ref, excitation_u=exc_u, excitation_y=exc_y)
    track = SeekSpec.uniform(0.0, 24, duration_s=0.012)
    a, b = (simulate_seeks(track, system, engine=e, **kw) for e in ("scalar", "lanes"))
    assert_identical(a.metrics, b.metrics)
    _same_trajectories(a.trajectories, b.trajectories)
    # the excitations and the reference are in the loop: the record differs without them
    c = simulate_seeks(track, system, engine="lanes", seed=4, record=[0, 5], reference=ref)
    assert not np.array_equal(a.trajectories[0]["plant_current_a"], c.trajectories[0]["plant_current_a"])
    assert np.max(np.abs(a.trajectories[0]["reference_tracks"])) == pytest.approx(0.3, rel=1e-3)


def test_lane_kernel_is_packed_and_never_contracts():
    """The compiled block kernel does its arithmetic in packed registers (no fused
    multiply-adds: contraction would change the numbers)."""
    from vsme.simulate.roofline import lane_asm_summary

    asm = lane_asm_summary()
    packed = asm["packed_zmm"] + asm["packed_ymm"]
    assert packed > 200
    assert asm["fma"] == 0
    assert asm["packed_fraction"] > 0.75  # the scalar rest: random numbers and refills


def test_counted_numbers_count_what_they_compute():
    c: Counter[str] = Counter()
    x, y = Counted(3.0, c), Counted(4.0, c)
    z = abs(-(x * y + 2.0) / y - 1.0)
    assert z.v == pytest.approx(4.5) and c["flops"] == 4 and c["divisions"] == 1 and c["other"] == 2
    assert (x < y) and c["other"] == 3


@pytest.mark.parametrize("overrides", [{}, {"seek": {"max_substep_s": 2e-6}}, {"drive": {"modes": [], "delay_s": 0.0}}])
def test_plant_count_is_the_modal_kernel_formula(overrides):
    """Per sub-step: friction 2N + 1, viscous 3, drive - f 1, 10 per 2x2 block, the
    slip update N + 1; per segment the drive 2."""
    system = SeekSystem.from_config(vsme.default_config().with_overrides(**overrides))
    plan = system.plan
    k, _, _, visc = system.drive.friction_arrays()
    N, nb = k.size, plan.modal_coef.shape[1]
    per_substep = (2 * N + 1 if N else 0) + (3 if visc else 0) + 1 + 10 * nb + (N + 1 if N else 0)
    expected = 2 * 2 + int(plan.nsteps.sum()) * per_substep
    assert plant_ops(system).flops == expected


def test_a_notch_section_adds_nine_flops_per_update():
    base = SeekSystem.from_config()
    notched = SeekSystem.from_config(vsme.default_config().with_overrides(notch={"filters": [[4100.0, -20.0, 0.1]]}))
    assert controller_ops(notched).flops - controller_ops(base).flops == pytest.approx(9.0)
    assert count_ops(lambda a, b: a * b + b, ("count", 2.0), 3.0).flops == 2


def test_bench_reports_both_engines_and_the_roofline():
    """The keys ``vsme bench --json`` promises, consistent with each other (no timing
    is asserted: the machine may be shared)."""
    from vsme.simulate.bench import run_bench

    out = run_bench(n_seeks=2 * LANES, repeats=1, pc_repeats=1, asm=False)
    for key in ("ns_per_step", "scalar_ns_per_step", "flops_per_step", "gflops_per_core", "peak_gflops_per_core",
                "fraction_of_peak", "python_control_ratio", "meets_targets"):
        assert key in out, key
    assert out["engines_identical"] and out["engine"] == "lanes" and out["lanes"] == LANES
    assert out["flops_per_step"] == pytest.approx(out["ops_per_step"]["total"]["flops"])
    assert out["gflops_per_core"] == pytest.approx(out["flops_per_step"] / out["cpu_ns_per_step"])
    assert out["fraction_of_peak"] == pytest.approx(out["gflops_per_core"] / out["peak_gflops_per_core"])
    assert min(out["ns_per_step"], out["scalar_ns_per_step"], out["peak_gflops_per_core"], out["rng_ns_per_step"],
               out["scalar_rng_ns_per_step"]) > 0
    t = out["ops_per_step"]["total"]
    assert out["flop_floor_ns_per_step"] == pytest.approx(t["flops"] / out["peak_mul_add_gflops_per_core"])
    assert out["division_floor_ns_per_step"] == pytest.approx(t["divisions"] * out["division_ns"])
    assert out["op_floor_ns_per_step"] == pytest.approx(
        (t["flops"] - t["divisions"] + t["other"]) / out["peak_mul_add_gflops_per_core"]
        + out["division_floor_ns_per_step"])
    # the step target scales with the multiply-plus-add peak (the arithmetic the engine may use)
    from vsme.simulate.bench import step_target_ns

    assert out["targets"]["ns_per_step_max"] == pytest.approx(step_target_ns(out["peak_mul_add_gflops_per_core"]))
    assert out["targets"]["reference_peak_gflops_per_core"] == 56.0  # the issue's measured peak of this machine


def test_the_noise_is_counted_from_the_generator_source():
    """A normal pair, counted by hand from ``rng_kernels``: log 30 flops (f = m - 1, hfsq 2,
    2 + f, the division, z, w, t1 5, t2 7, R, the result 8, the select's m * 0.5 and k 2),
    sincos 36 (t, t + 0.5, t - n, x, z; sin 13; cos 18), sqrt(-2 log u1) 2 and the two
    products 2; plus the exponent's conversion (2) and the two uniforms (4) added from the
    source: 76 flops, of them 2 slow (the division and the square root)."""
    from vsme.simulate.opcount import Counted, _python, rng_ops
    from vsme.simulate.rng_kernels import _log_split, sincos2pi_nb

    ops = rng_ops()
    assert ops.divisions == 2
    c: Counter[str] = Counter()
    _python(sincos2pi_nb)(Counted(0.3, c))
    assert c["flops"] == 36 and c["other"] == 9  # the floor, 6 comparisons of n, 2 negations
    c.clear()
    _python(_log_split)(Counted(1.2, c), Counted(-3.0, c))
    assert c["flops"] == 30 and c["divisions"] == 1 and c["other"] == 1
    assert ops.flops == 30 + 36 + 4 + 6


def test_a_lane_block_is_read_row_by_row_from_its_base_and_must_be_c_contiguous() -> None:
    """Rows of a block are addressed as ``row * LANES`` doubles from its base (not through
    the array's strides), so a block of another layout is refused when a kernel compiles."""
    from vsme._simd import lane_get, lane_put

    @numba.njit
    def copy_row(a, out, row):  # noqa: ANN001
        lane_put(out, 0, lane_get(a, row))

    a = np.arange(3.0 * LANES).reshape(3, LANES)
    out = np.zeros((1, LANES))
    for row in range(3):
        copy_row(a, out, row)
        assert np.array_equal(out[0], a[row])
    # numba re-raises the overload's TypeError as a TypingError in some releases (0.59)
    with pytest.raises((TypeError, numba.core.errors.TypingError), match="C-contiguous float64"):
        copy_row(np.zeros((3, 2 * LANES))[:, ::2], out, 0)
