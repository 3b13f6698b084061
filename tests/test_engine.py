"""The batched seek engine against a plain-Python loop, the linear closed loop of
Eq. 36, batch invariance, the discontinuous term's sign, its low-pass, the DAC limit
and input validation."""

from __future__ import annotations

import numpy as np
import pytest

import vsme
from vsme.plant.kernels import advance_period
from vsme.runtime.controller import Controller
from vsme.runtime.kernel import step
from vsme.runtime.params import S_MODE, S_V, S_VPRIME, VsmSettings, controller_params, new_state
from vsme.runtime.reference import MinimumJerkSeek
from vsme.simulate.plan import substep_plan
from vsme.simulate.rng import normal_np, seek_key
from vsme.simulate.seeks import SeekSpec, simulate_seeks
from vsme.simulate.system import SeekSystem


def _vsm(**kw):
    """The preset's [vsm] settings with some fields changed."""
    return VsmSettings.from_config(vsme.default_config()).replace(**kw)

LINEAR = {
    "modes": [], "delay_s": 0.0, "friction": False, "pes_noise_tracks": 0.0, "torque_noise_a": 0.0,
    "dac_bits": 32, "adc_bits": 32, "dac_full_scale_a": 1.0,
}


def python_loop(cfg, distance_tracks, gain, seek_id, seed, estimator="vsme", vsm=None, duration_s=None):
    """The same closed loop written as a plain Python loop over the shared kernels."""
    system = SeekSystem.from_config(cfg, estimator=estimator)
    if vsm is not None:
        system = system.replace(vsm=vsm)
    d, dm, st = system.design, system.drive, system.settings
    vs = system.vsm
    cp = controller_params(d, estimator=estimator, vsm=vs, track_rad=dm.track_rad, dac_lsb_a=dm.dac_lsb_a,
                           dac_full_scale_a=dm.dac_full_scale_a)
    plan = substep_plan(dm, d.model.Tm, st.max_substep_s)
    k, cap, fs, visc = dm.friction_arrays()
    Tm, r, tr = d.model.Tm, d.model.r, dm.track_rad
    X = distance_tracks * tr
    # the duration rule written out (Mizoshita profile peak 10/sqrt(3) X / (Kf T^2) = margin I_fs)
    T = max(np.sqrt(10 / np.sqrt(3) * abs(X) / (dm.vcm_gain * dm.dac_full_scale_a * st.current_margin)), st.min_time_s)
    dur = T + st.post_seek_s if duration_s is None else duration_s
    n_upd = int(np.ceil(dur / d.model.Ts - 1e-9)) * r
    x = np.zeros(plan.C.size)
    slip = np.zeros(k.size)
    cs = new_state(d.model.n)
    hist = []
    kn = seek_key(seed, seek_id, 0)  # frame k: normal pair k, cosine PES, sine torque
    ref = MinimumJerkSeek(X, T) if X != 0 else None
    pos, cur = [], []
    y = 0.0
    for j in range(n_upd):
        t = j * Tm
        i = j % r
        yp = float(plan.C @ x)
        if i == 0:
            yt = yp / tr + dm.pes_noise_tracks * float(normal_np(kn, 2 * (j // r)))
            lsb = dm.pes_lsb_tracks
            y = np.floor(yt / lsb + 0.5) * lsb * tr
        if ref is not None:
            (rp, rv), (rpn, rvn) = ref.state(t), ref.state(t + Tm)
        else:
            rp = rv = rpn = rvn = 0.0
        cs[S_MODE] = 1.0 if (ref is not None and t < T) else 0.0  # seek mode while the reference moves
        u, _ = step(cp, cs, i, y, float(rp), float(rv), float(rpn), float(rvn))
        pos.append(yp / tr)
        cur.append(u)
        hist.append(u)
        dd = plan.d
        ul = hist[j - dd] if j - dd >= 0 else 0.0
        ue = hist[j - dd - 1] if j - dd - 1 >= 0 else 0.0
        tq = dm.bias_current_a + dm.torque_noise_a * float(normal_np(kn, 2 * (j // r) + 1))
        advance_period(x, slip, ue, ul, gain * dm.gain_factor, tq, plan.Ad, plan.Bd, plan.nsteps, k, cap, fs, visc)
    return np.array(pos), np.array(cur)


@pytest.mark.parametrize("estimator", ["vsme", "conventional"])
def test_engine_equals_python_loop(estimator):
    # default drive: all modes, delay, quantisers, noise, friction
    cfg = vsme.default_config()
    spec = SeekSpec(np.array([8.0, -3.0, 40.0]), np.array([0.7, 1.0, 1.3]), 1.0, 1.0, np.array([5, 11, 2]))
    res = simulate_seeks(spec, SeekSystem.from_config(cfg, estimator=estimator), seed=9, record=[0, 1, 2])
    for b in range(3):
        pos, cur = python_loop(cfg, spec.distance_tracks[b], spec.gain_factor[b], int(spec.seek_id[b]), 9, estimator)
        tr = res.trajectories[b]
        np.testing.assert_allclose(tr["position_tracks"], pos, rtol=0, atol=1e-9)
        np.testing.assert_allclose(tr["current_a"], cur, rtol=0, atol=1e-12)


def test_batch_size_and_order_invariance():
    cfg = vsme.default_config()
    rng = np.random.default_rng(3)
    n = 64
    spec = SeekSpec(rng.uniform(-50, 50, n), rng.uniform(0.7, 1.3, n), rng.uniform(0.5, 3, n), 1.0,
                    np.arange(100, 100 + n, dtype=np.uint64))
    system = SeekSystem.from_config(cfg)
    full = simulate_seeks(spec, system, seed=4).metrics
    for size in (1, 7):
        for start in range(0, 14, size):
            part = simulate_seeks(spec.take(slice(start, start + size)), system, seed=4).metrics
            for key, v in part.items():
                np.testing.assert_array_equal(v, full[key][start : start + size], err_msg=key)
    perm = rng.permutation(n)
    shuffled = simulate_seeks(spec.take(perm), system, seed=4).metrics
    for key, v in shuffled.items():
        np.testing.assert_array_equal(v, full[key][perm], err_msg=key)
    # a different seed changes the noise, hence the results
    other = simulate_seeks(spec, system, seed=5).metrics
    assert not np.array_equal(other["rms_estimation_error_tracks"], full["rms_estimation_error_tracks"])


def test_linear_run_shows_eq36_dynamics():
    """With every nonlinearity off, the frame-rate position after a measurement impulse
    obeys the characteristic polynomial of the Eq. 36 matrix (its eigenvalues: paper Sec. 3.1)."""
    cfg = vsme.default_config().with_overrides(drive=LINEAR)
    d = vsme.design_controller(cfg)
    eig = d.closed_loop.eigenvalues
    coeffs = np.real(np.poly(eig))  # z^5 + a1 z^4 + ...
    n_frames = 100  # 6.7 ms: covers the 0.7 ms reference and the 5.5 ms seek-failure test
    exc = np.zeros(n_frames)
    exc[0] = (
        0.5 * vsme.DriveModel.from_config(cfg).track_rad
    )  # a measurement glitch at frame 0 starts the free response
    spec = SeekSpec.uniform(0.0, 1, duration_s=n_frames * d.model.Ts)
    system = SeekSystem.from_config(cfg).replace(vsm=_vsm(law="none", integrate_in_seek=True, integral_release_s=0.0))
    res = simulate_seeks(spec, system, record=[0], excitation_y=exc)
    y = res.trajectories[0]["position_tracks"][:: d.model.r]  # x(k, 0), frames
    assert np.max(np.abs(y)) > 1e-3  # the impulse did move the head
    m = len(coeffs) - 1
    resid = [np.dot(coeffs, y[k + m : k - 1 if k else None : -1]) for k in range(1, len(y) - m)]
    scale = np.max(np.abs(y))
    assert np.max(np.abs(resid)) < 1e-7 * scale  # 32-bit quantisers leave ~1e-9
    # and not by accident: another set of eigenvalues does not annihilate the sequence
    perturbed = eig * 0.99  # every eigenvalue moved 1 % toward the origin
    wrong = np.real(np.poly(perturbed))
    resid_w = [np.dot(wrong, y[k + m : k - 1 if k else None : -1]) for k in range(1, len(y) - m)]
    assert np.max(np.abs(resid_w)) > 1e-5 * scale


def test_discontinuous_term_sign():
    """The term must push the estimate toward the measurement: with the sign reversed
    the estimator is driven away and the loop diverges (design notes)."""
    cfg = vsme.default_config().with_overrides(drive={"friction": False, "bias_current_a": 0.01})
    spec = SeekSpec.uniform(0.0, 2, duration_s=0.02)
    system = SeekSystem.from_config(cfg)
    ok = simulate_seeks(spec, system.replace(vsm=_vsm(law="eq42", gamma=2.0, delta_tracks=0.05))).metrics
    bad = simulate_seeks(spec, system.replace(vsm=_vsm(law="eq42", gamma=2.0, delta_tracks=0.05, sign=-1.0))).metrics
    # not diverged; the 10 mA bias leaves Eq. 27's constant-force offset (about 0.18
    # track, test_linear_models), outside the settle window: unsettled (3), not ok
    assert np.all(ok["status"] == 3)
    assert np.all(ok["rms_estimation_error_tracks"] < 0.1)
    assert np.all(bad["status"] == 2)


def test_lowpass_cutoff():
    """v = a v + (1 - a) v' with a = exp(-2 pi f Ts): the recorded sequence identifies
    the 2 kHz corner of Sec. 3.1."""
    d = vsme.design_controller()
    ctl = Controller(d, vsm=_vsm(law="eq41", lowpass_hz=2000.0), track_rad=7e-6)
    rng = np.random.default_rng(0)
    vs, vps = [0.0], []
    for _ in range(40):
        y = 1e-6 * rng.standard_normal()
        ctl.frame(y, refs=np.zeros((4, 2)) + [[0, 0]])
        vs.append(ctl.state[S_V])
        vps.append(ctl.state[S_VPRIME])
    v = np.array(vs)
    vp = np.array(vps)
    assert np.max(np.abs(vp)) > 0
    # least squares for a in v[k] - v'[k] = a (v[k-1] - v'[k])
    A = v[:-1] - vp
    bvec = v[1:] - vp
    a = float(A @ bvec / (A @ A))
    f = -np.log(a) / (2 * np.pi * d.model.Ts)
    assert f == pytest.approx(2000.0, rel=1e-9)


def test_dac_saturation_respected():
    cfg = vsme.default_config().with_overrides(drive={"dac_full_scale_a": 0.05}, seek={"current_margin": 1.0})
    spec = SeekSpec.uniform(2000.0, 1)
    res = simulate_seeks(spec, SeekSystem.from_config(cfg), record=[0])
    u = res.trajectories[0]["current_a"]
    assert np.max(np.abs(u)) <= 0.05 + 1e-15
    assert np.isclose(np.max(np.abs(u)), 0.05)
    assert res.metrics["status"][0] in (1, 2)
    assert res.metrics["peak_current_a"][0] <= 0.05


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"gain_factor": 0.0}, "gain_factor"),
        ({"gain_factor": -1.0}, "gain_factor"),
        ({"friction_scale": -1.0}, "friction_scale"),
        ({"disturbance_level": np.nan}, "disturbance_level"),
    ],
)
def test_bad_seek_parameters(kwargs, name):
    base = dict(distance_tracks=[1.0], gain_factor=1.0, friction_scale=1.0, disturbance_level=1.0, seek_id=[0])
    base.update(kwargs)
    with pytest.raises(vsme.ParameterError, match=name):
        SeekSpec(**base)


def test_bad_estimator_and_seed():
    spec = SeekSpec.uniform(1.0)
    with pytest.raises(vsme.ParameterError, match="estimator"):
        SeekSystem.from_config(estimator="kalman")
    with pytest.raises(vsme.ParameterError, match="seed"):
        simulate_seeks(spec, seed=-1)
    with pytest.raises(vsme.ParameterError, match="vsm.law"):
        _vsm(law="eq43")
    with pytest.raises(vsme.ParameterError, match="system"):
        simulate_seeks(spec, vsme.design_controller())


def test_rng_numpy_equals_numba():
    from vsme.simulate.rng import uniform_np
    from vsme.simulate.rng_kernels import key_nb, normal_nb, uniform_nb

    for sid in (0, 1, 2**40 + 3):
        kn = seek_key(123, sid, 0)
        assert int(kn) == int(key_nb(123, sid, 0))
        c = np.arange(50)
        np.testing.assert_array_equal(uniform_np(kn, c), [uniform_nb(np.uint64(kn), int(i)) for i in c])
        np.testing.assert_array_equal(normal_np(kn, c), [normal_nb(np.uint64(kn), int(i)) for i in c])


def test_compiled_kernel_is_loaded_from_the_disk_cache():
    """A second process loads the batch kernels (lane and scalar engine) from numba's
    on-disk cache instead of compiling them again (counted by the dispatchers, not timed)."""
    import subprocess
    import sys

    code = (
        "from vsme.simulate.seeks import SeekSpec, simulate_seeks\n"
        "from vsme.simulate.kernel import run_batch_kernel\n"
        "from vsme.simulate.lanes import run_lanes_kernel\n"
        "for engine in ('lanes', 'scalar'):\n"
        "    simulate_seeks(SeekSpec.uniform(1.0, 1, duration_s=7e-3), engine=engine)\n"
        "for k in (run_lanes_kernel, run_batch_kernel):\n"
        "    print(sum(k.stats.cache_hits.values()), sum(k.stats.cache_misses.values()))\n"
    )
    for _ in range(2):  # the first run may have to write the cache
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    for line in out.stdout.splitlines():
        hits, misses = map(int, line.split())
        assert hits >= 1 and misses == 0


@pytest.mark.parametrize("compiled", [False, True])
def test_python_control_loop_is_the_engine_loop(compiled):
    """The benchmark's python-control nlsys runs the same closed loop as the engine."""
    import control

    from vsme.simulate.bench import python_control_loop

    sys_, x0, tp, meta = python_control_loop(duration_s=0.01, distance_tracks=8.0, compiled=compiled)
    resp = control.input_output_response(sys_, tp, 0.0, x0)
    pos = meta["plan"].C @ resp.outputs / meta["track"]
    res = simulate_seeks(SeekSpec.uniform(8.0, 1, duration_s=0.01), record=[0])
    np.testing.assert_allclose(pos[:-1], res.trajectories[0]["position_tracks"], rtol=0, atol=1e-9)


def test_controller_loop_equals_engine():
    """A loop built from the single-loop Controller reproduces the engine (same step)."""
    system = SeekSystem.from_config()
    d, dm, st = system.design, system.drive, system.settings
    ctl = system.controller()
    plan = substep_plan(dm, d.model.Tm, st.max_substep_s)
    k, cap, fs, visc = dm.friction_arrays()
    Tm, r, tr = d.model.Tm, d.model.r, dm.track_rad
    X = 8.0 * tr
    T = float(system.seek_duration(8.0))
    n_upd = int(np.ceil((T + st.post_seek_s) / d.model.Ts - 1e-9)) * r
    ref = MinimumJerkSeek(X, T)
    kn = seek_key(0, 0, 0)
    x, slip, hist, pos = np.zeros(plan.C.size), np.zeros(k.size), [], []
    y = 0.0
    for j in range(n_upd):
        t = j * Tm
        if j % r == 0:
            yt = float(plan.C @ x) / tr + dm.pes_noise_tracks * float(normal_np(kn, 2 * (j // r)))
            y = np.floor(yt / dm.pes_lsb_tracks + 0.5) * dm.pes_lsb_tracks * tr
        pos.append(float(plan.C @ x) / tr)
        ctl.seek_mode = t < T
        u = ctl.update(y if j % r == 0 else None, ref.state(t), ref.state(t + Tm))
        hist.append(u)
        ul = hist[j - plan.d] if j - plan.d >= 0 else 0.0
        ue = hist[j - plan.d - 1] if j - plan.d - 1 >= 0 else 0.0
        tq = dm.bias_current_a + dm.torque_noise_a * float(normal_np(kn, 2 * (j // r) + 1))
        advance_period(x, slip, ue, ul, dm.gain_factor, tq, plan.Ad, plan.Bd, plan.nsteps, k, cap, fs, visc)
    res = simulate_seeks(SeekSpec.uniform(8.0, 1), system, record=[0])
    np.testing.assert_allclose(pos, res.trajectories[0]["position_tracks"], rtol=0, atol=1e-9)


def test_controller_rejects_non_finite_reference():
    ctl = SeekSystem.from_config().controller()
    with pytest.raises(vsme.ParameterError, match="ref_now"):
        ctl.update(0.0, (np.nan, 0.0))


def test_a_head_that_leaves_the_window_is_not_settled():
    """Issue 8: a seek not inside its settle window at the end is never "ok" with a
    settle time. A current step after the head settled pushes it out of the window."""
    system = SeekSystem.from_config()
    dur = 0.008
    spec = SeekSpec.uniform(8.0, 1, duration_s=dur)
    calm = simulate_seeks(spec, system).metrics
    assert calm["status"][0] == 0 and np.isfinite(calm["settle_time_s"][0])
    n_upd = int(round(dur / system.design.model.Tm)) + 3 * system.design.model.r
    kick = np.zeros(n_upd)
    kick[int(0.006 / system.design.model.Tm):] = 0.05  # 50 mA from 6 ms on: a constant force
    pushed = simulate_seeks(spec, system, excitation_u=kick).metrics
    assert calm["settle_time_s"][0] < 0.006  # it had settled before the push
    assert pushed["status"][0] == 3 and np.isinf(pushed["settle_time_s"][0])
    assert abs(pushed["final_error_tracks"][0]) > system.settings.settle_window_tracks


@pytest.mark.parametrize("sampling_hz,multirate", [(1 / 19.84e-6, 2), (50400.0, 2), (10000.0, 1), (15000.0, 3)])
def test_frame_rounding_at_any_sampling_rate(sampling_hz, multirate):
    """Issue 8: at Ts = 19.84 us the full-stroke seek of the reproduction was refused
    because its duration, reference plus the seek-failure test, ended between the last
    update and the frame's end. A duration that covers the test gets the frames it needs
    (the last update reaches the end of the test); one that does not is still refused."""
    system = SeekSystem.from_config(vsme.default_config().with_overrides(
        drive={"sampling_hz": sampling_hz, "multirate": multirate}))
    st, mdl = system.settings, system.design.model
    dist = np.array([70000.0, 69000.0, 8.0, 1.0])
    need = np.asarray(system.seek_duration(dist), dtype=float) + st.record_after_seek_s
    out = simulate_seeks(SeekSpec(dist, 1.0, 1.0, 1.0, np.arange(4, dtype=np.uint64), need), system, seed=1,
                         record=[0, 1, 2, 3])
    for b, tr in out.trajectories.items():
        assert tr["t_s"][-1] >= need[b] - 1e-12  # the last update reaches the end of the test
        assert tr["t_s"][-1] < need[b] + mdl.Ts + mdl.Tm  # and not more than a frame beyond it
    with pytest.raises(vsme.ParameterError, match="duration_s"):
        simulate_seeks(SeekSpec(dist[:1], 1.0, 1.0, 1.0, np.arange(1, dtype=np.uint64), need[:1] - 1e-4), system)


def test_a_diverged_seek_records_only_the_updates_it_ran():
    """Issue 8: a seek that diverges ends early; its recorded trajectory stops where it
    stopped (the updates after it are not zeros, which drew a line back to the origin)."""
    base = SeekSystem.from_config(
        vsme.default_config().with_overrides(drive={"friction": False, "bias_current_a": 0.01})
    )
    diverging = base.with_vsm(law="eq42", gamma=2.0, delta_tracks=0.05, sign=-1.0)  # the wrong sign
    spec = SeekSpec(np.array([0.5]), 1.0, 1.0, 1.0, np.arange(1, dtype=np.uint64), np.array([0.02]))
    out = simulate_seeks(spec, diverging, seed=3, record=[0])
    assert int(out.metrics["status"][0]) == 2
    tr = out.trajectories[0]
    n_full = int(np.ceil(0.02 / diverging.design.model.Ts - 1e-9)) * diverging.design.model.r
    assert 0 < tr["t_s"].size < n_full
    assert np.all(np.diff(tr["t_s"]) > 0) and np.all(np.isfinite(tr["t_s"]))
    assert abs(tr["position_tracks"][-1]) > diverging.settings.diverge_tracks * 0.5
