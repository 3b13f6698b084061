"""End-to-end test of ``vsme reproduce --quick`` and unit tests of its parts.

The quick run (same experiments, fewer seeks, shorter records) is run once through
the CLI into a temporary directory. Checked: every file is written, ``results.json``
has every required key, every figure the HTML (and the Markdown) references exists,
the verdicts in ``results.json`` are those the findings rules give on its numbers,
the report states each verdict plainly, and the findings that hold on this drive
model at quick size hold (the others must be reported as not holding).
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from vsme.cli.main import main
from vsme.experiments import calibration as calmod
from vsme.experiments import readings, tuning
from vsme.experiments.context import make_context
from vsme.experiments.random_seeks import paper_population
from vsme.experiments.runner import REQUIRED_KEYS

#: Findings that hold on the current drive model at quick size (the full run agrees);
#: see the report for the numbers of the others.
HOLD_AT_QUICK = ("open_loop_crossover", "seek8_vsme_1ms", "symptom_zhat", "random_conventional_12pct",
                 "random_vsme_below_1pct", "random_separated")


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    out = tmp_path_factory.mktemp("reproduce")
    assert main(["reproduce", "--quick", "--quiet", "--out", str(out)]) == 0
    return out, json.loads((out / "results.json").read_text(encoding="utf-8"))


def _get(d: dict, path: str) -> dict:
    for part in path.split("/"):
        d = d[part]
    return d


def test_every_file_written(quick_run) -> None:
    out, res = quick_run
    for name in ("report.html", "report.md", "results.json"):
        assert (out / name).is_file() and (out / name).stat().st_size > 0
    assert len(res["figures"]) >= 12
    for f in res["figures"]:
        p = out / f["file"]
        assert p.is_file() and p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_results_have_every_key(quick_run) -> None:
    _, res = quick_run
    for path, keys in REQUIRED_KEYS.items():
        d = _get(res, path)
        for k in keys:
            assert k in d, f"{path}.{k} missing"
    for f in ("500", "5000"):
        for k in REQUIRED_KEYS["sinusoid/500"]:
            assert isinstance(res["sinusoid"][f][k], float) and res["sinusoid"][f][k] > 0
    s8 = res["seek_8track"]
    assert len(s8["conventional_settle_s"]) == 10 and len(s8["vsme_settle_s"]) == 10
    rs = res["random_seek"]
    for c in ("conventional", "vsme"):
        for k in REQUIRED_KEYS["random_seek/conventional"]:
            assert k in rs[c]
        lo, hi = rs[c]["ci95"]
        assert 0.0 <= lo <= rs[c]["off_track_probability"] <= hi <= 1.0
        assert rs[c]["n"] == rs["n"] == make_context(quick=True).sizes.random_seeks
    ol = res["open_loop"]
    assert all(isinstance(ol[k], float) for k in REQUIRED_KEYS["open_loop"])
    assert res["paper"]["random_seek"]["conventional_off_track_probability"] == 0.12
    assert res["meta"]["quick"] is True


def test_every_referenced_figure_exists(quick_run) -> None:
    out, res = quick_run
    html = (out / "report.html").read_text(encoding="utf-8")
    srcs = re.findall(r'<img src="([^"]+)"', html)
    assert len(srcs) == len(res["figures"])
    for s in srcs:
        assert (out / s).is_file(), s
    md = (out / "report.md").read_text(encoding="utf-8")
    for s in re.findall(r"!\[[^\]]*\]\(([^)]+)\)", md):
        assert (out / s).is_file(), s
    assert "<script" not in html and "http://" not in html and "https://" not in html


def test_verdicts_are_stated_in_the_report(quick_run) -> None:
    out, res = quick_run
    md = (out / "report.md").read_text(encoding="utf-8")
    for f in res["findings"]:
        word = "holds" if f["holds"] else "does not hold"
        row = [ln for ln in md.splitlines() if ln.startswith("| ") and f["claim"] in ln and f["measured"] in ln]
        assert row and row[0].rstrip().endswith(f"| {word} |"), f["key"]


@pytest.mark.parametrize("key", HOLD_AT_QUICK)
def test_findings_that_hold_on_this_model(quick_run, key: str) -> None:
    _, res = quick_run
    f = {x["key"]: x for x in res["findings"]}[key]
    assert f["holds"], f["measured"]


def test_sets_are_disjoint_and_calibration_is_stated(quick_run) -> None:
    out, res = quick_run
    sets = res["sets"]
    ranges = [range(s["first_id"], s["first_id"] + s["n"]) for s in sets.values()]
    for i, a in enumerate(ranges):
        for b in ranges[i + 1:]:
            assert not set(a) & set(b)
    md = (out / "report.md").read_text(encoding="utf-8")
    assert "special_scale" in md and "gamma" in md and "delta" in md and "--recalibrate" in md
    assert "conventional controller only" in md
    assert res["used"]["special_scale"] == pytest.approx(res["random_seek"]["special_scale"])


def test_roles_and_headline(quick_run) -> None:
    out, res = quick_run
    roles = {f["key"]: f["role"] for f in res["findings"]}
    assert set(roles.values()) == {"calibration", "prediction"}
    # what the drive was fitted to (paper Sec. 3: Fig. 8 conventional, 12 %, ~1 kHz) is calibration
    assert roles["random_conventional_12pct"] == roles["seek8_conventional_2p5ms"] == "calibration"
    assert all(roles[k] == "prediction" for k in roles if "vsme" in k or k.startswith("sinusoid"))
    pred = [f for f in res["findings"] if f["role"] == "prediction"]
    n = sum(1 for f in pred if f["holds"])
    md = (out / "report.md").read_text(encoding="utf-8")
    assert f"**{n} of {len(pred)} predictions hold**" in md


def test_cli_errors_are_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "a_file"
    f.write_text("x")
    assert main(["reproduce", "--quick", "--quiet", "--out", str(f)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "out" in err
    assert main(["reproduce", str(tmp_path / "missing.toml"), "--quick", "--quiet", "--out", str(tmp_path / "o")]) == 2
    assert capsys.readouterr().err.count("\n") == 1


def test_distances_are_counter_based() -> None:
    pop = paper_population(make_context(quick=True))
    a, b = pop.draw(5, 100, 500), pop.draw(5, 300, 400)
    np.testing.assert_array_equal(a["distance_tracks"][200:300], b["distance_tracks"])
    np.testing.assert_array_equal(a["seek_id"][200:300], b["seek_id"])
    d = a["distance_tracks"]
    assert np.all((np.abs(d) >= 1.0) & (np.abs(d) <= 70000.0)) and np.all(d == np.round(d))
    assert 0.4 < np.mean(d > 0) < 0.6
    assert not np.array_equal(pop.draw(6, 100, 500)["distance_tracks"], d)


def test_delta_rule() -> None:
    ctx = make_context(quick=True)
    d, why = tuning.delta_rule(ctx)
    assert d == pytest.approx(ctx.cfg.reproduce.delta_noise_multiple * ctx.cfg.drive.pes_noise_tracks)
    assert "PES noise" in why
    assert ctx.cfg.vsm.delta == pytest.approx(d), "the [vsm] delta default should follow the documented rule"


def test_calibration_never_runs_the_vsme(monkeypatch: pytest.MonkeyPatch) -> None:
    """The drive calibration is fitted to the conventional controller only: with every
    other estimator's code path disabled it still runs (tiny sizes)."""
    from vsme.simulate.system import SeekSystem

    original = SeekSystem.__post_init__

    def only_conventional(self: SeekSystem) -> None:
        if self.estimator != "conventional":
            raise AssertionError(f"the calibration built a {self.estimator} system")
        original(self)

    ctx = make_context(quick=True)  # built before the patch (it holds the VSME system)
    monkeypatch.setattr(SeekSystem, "__post_init__", only_conventional)
    rec = calmod.calibrate_drive(ctx, seeks=8, maxiter=1, popsize=1, seed=3, polish=3)
    assert rec["evaluations"] >= len(calmod.PARAMETERS)
    J, resid = calmod.loss(rec["measures"])
    assert rec["loss"] == J and set(resid) == set(rec["met"])
    for p in calmod.PARAMETERS:  # the result stays inside the documented ranges
        assert p.lo <= rec["values"][p.name] <= p.hi, p.name
    with pytest.raises(AssertionError, match="vsme"):
        SeekSystem.from_config()


def test_loss_is_zero_at_the_targets() -> None:
    meas = {"seek8_conventional_settle_s": 2.5e-3, "special_off_track": 0.12, "normal_off_track": 0.0,
            "crossover_hz": 1100.0, "loops": {"1": {"stable": True}}}
    assert calmod.loss(meas)[0] == 0.0
    worse = dict(meas, special_off_track=0.16, loops={"1": {"stable": False}})
    J, r = calmod.loss(worse)
    assert r["special_off_track"] == pytest.approx(2.0) and r["stability"] == 10.0 and J == pytest.approx(104.0)


def test_reading_rule(monkeypatch: pytest.MonkeyPatch) -> None:
    """The rule of vsme.experiments.readings on planted tables: a reading must never fail
    more seeks than the conventional controller in a decade; then the fewest failures,
    then the earlier (gentler) reading."""
    planted = {"printed": (3, 9), "seek_hold": (5, 12), "release_0.3ms": (0, 0), "release_0.5ms": (0, 0),
               "conditional_0.02": (0, 1), "delay_model": (0, 0)}

    def fake(ctx, conv, vs, first, n, distance="log_uniform"):  # noqa: ARG001  (the patched function's signature)
        name = next(r.name for r in readings.READINGS if all(vs.vsm.__dict__[k] == v for k, v in r.vsm.items())
                    and bool(r.design) == (conv.design.model.n > 2))
        worst, fails = planted.get(name, (1, 5))
        t = {"worst_excess": worst, "vsme_failures": fails, "conventional_failures": 10,
             "vsme_settle_after_reference_s_median": 1e-3}
        return {"normal": t, "special": t}

    monkeypatch.setattr(readings, "compare_on", fake)
    rec = readings.choose(make_context(quick=True), 10)
    assert rec["chosen"] == "release_0.3ms"  # ties with release_0.5ms go to the earlier reading
    rows = {r["name"]: r for r in rec["rows"]}
    assert not rows["printed"]["passes"] and rows["conditional_0.02"]["passes"]
    assert not rows["delay_model"]["admissible"]


def test_verdicts_against_the_raw_numbers(quick_run) -> None:
    """Every verdict recomputed here from results.json's raw numbers, independently of
    vsme.experiments.findings (criteria as the report's table states them; paper
    Sec. 3: 'around 1 kHz', Figs. 5-7, '1 ms' / 'almost 2.5 ms', Fig. 10 '5 ms',
    12 % and < 1 %)."""
    _, res = quick_run
    holds = {x["key"]: x["holds"] for x in res["findings"]}
    assert len(holds) == 17
    ol = res["open_loop"]
    fc = ol["crossover_hz"]
    assert holds["open_loop_crossover"] == (fc is not None and 1000 / 1.5 <= fc <= 1500)
    c = ol["vs_drive_loop_crossover_band"]
    want = (c["rms_mag_db"] <= 1.0 and c["rms_phase_deg"] <= 5.0) if c["bins"] else None
    assert holds["open_loop_no_chattering"] == want
    a, b = res["sinusoid"]["500"], res["sinusoid"]["5000"]
    nom, conv, vs = a["nominal_rms_est_error"], a["conventional_rms_est_error"], a["vsme_rms_est_error"]
    assert holds["sinusoid_500"] == (conv - nom >= 0.1 * nom and conv - vs >= 0.5 * (conv - nom))
    assert holds["sinusoid_5000"] == (b["vsme_rms_position_error"] <= 1.1 * b["conventional_rms_position_error"]
                                      and b["vsme_rms_est_error"] <= 1.1 * b["conventional_rms_est_error"])
    s8 = res["seek_8track"]
    inf = float("inf")
    med = {
        k: float(np.median([inf if v is None else v for v in s8[f"{k}_settle_s"]])) for k in ("vsme", "conventional")
    }
    for key, who, tgt in (("seek8_vsme_1ms", "vsme", 1e-3), ("seek8_conventional_2p5ms", "conventional", 2.5e-3)):
        want8 = None if med[who] == inf else abs(med[who] - tgt) <= 0.3 * tgt
        assert holds[key] == want8, key
    vmax = max(inf if v is None else v for v in s8["vsme_settle_s"])
    cmin = min(inf if v is None else v for v in s8["conventional_settle_s"])
    assert holds["seek8_vsme_faster"] == (vmax < cmin)
    sy = res["symptom"]
    sens = sy["sensitivity"]
    assert holds["symptom_zhat"] == (sens["zhat"] > max(sens["position"], sens["estimation_error"]))
    st_s, st_n = sy["special"]["settle_after_reference_s"], sy["normal"]["settle_after_reference_s"]
    st_s = inf if st_s is None else st_s
    st_n = inf if st_n is None else st_n
    assert holds["symptom_not_settled"] == (st_s > 5e-3 and st_n < st_s)
    rc, rv = res["random_seek"]["conventional"], res["random_seek"]["vsme"]
    assert holds["random_conventional_12pct"] == (rc["ci95"][0] <= 0.15 and rc["ci95"][1] >= 0.09)
    assert holds["random_vsme_below_1pct"] == (rv["off_track_probability"] < 0.01)
    assert holds["random_separated"] == (rv["ci95"][1] < 0.5 * rc["ci95"][0])
    sc, sv = rc["settle_after_reference_s_median"], rv["settle_after_reference_s_median"]
    tm = res["random_seek"]["update_s"]  # lower by more than one control update, the settle times' resolution
    assert tm == pytest.approx(1 / 45000)  # paper Table 1: 15 kHz PES sampling, 3 control updates a sample
    assert holds["random_settle_faster"] == (sv is not None and (sc is None or sv < sc - tm))
    cn = res["random_seek"]["conditions"]["normal"]["conventional"]
    assert holds["normal_conventional_rare"] == (cn["off_track_probability"] <= 0.01)
    ev = res["every_seek"]
    ps = [r["p_vsme_worse"] for t in ("normal", "special") for r in ev[t]["decades"]]
    assert holds["every_seek"] == (min(ps) >= 0.05)
    # the settling finding in the paper's own +-2.5 % window (issue 17)
    fc, fv = rc["fine_settle_after_reference_s_median"], rv["fine_settle_after_reference_s_median"]
    assert holds["random_settle_faster_fine"] == (fv is not None and (fc is None or fv < fc - tm))
    # the population: every cell at most 1 % VSME failures and not significantly worse (one-sided exact McNemar 1 %)
    rb = res["robustness"]
    from scipy.stats import binom

    def cell_ok(c: dict) -> bool:
        m = c["vsme_only"] + c["conventional_only"]
        p = 1.0 if m == 0 else float(binom.sf(c["vsme_only"] - 1, m, 0.5))
        return c["vsme"]["failures"] <= 0.01 * c["seeks"] and p >= 0.01

    assert holds["population"] == all(cell_ok(c) for c in rb["cells"])
    assert len(rb["cells"]) == 20 and len(rb["entries"]) == 20 * 2 * len(rb["cells"][0]["decades"])


def test_findings_about_the_special_temperature_need_friction(quick_run) -> None:
    """Issue 8: with the pivot friction off the special temperature is the normal one,
    so the findings about it are "not applicable" (not held or failed by noise alone),
    the others keep their verdicts, and the report no longer says "friction x1.81"."""
    import copy

    from vsme.experiments.findings import NEEDS_FRICTION, evaluate_findings
    from vsme.report.writer import build_document

    _, res = quick_run
    base = {f.key: f for f in evaluate_findings(res)}
    assert all(f.applicable for f in base.values())
    off = copy.deepcopy(res)
    off["drive"]["friction"] = False
    for cond in ("normal", "special"):
        off["symptom"][cond]["friction"] = False
    got = {f.key: f for f in evaluate_findings(off)}
    assert set(got) == set(base) and NEEDS_FRICTION <= set(got)
    for key, f in got.items():
        if key in NEEDS_FRICTION:
            assert not f.applicable and f.holds is None and f.measured.startswith("not applicable")
        else:
            assert f.applicable and f.holds == base[key].holds
    off["findings"] = [f.as_dict() for f in got.values()]
    md = build_document(off).markdown()
    assert "not applicable" in md and "no pivot friction simulated" in md
    assert (
        f"friction x{res['symptom']['special']['friction_scale']:.3g})" not in md.split("Fig. 10: the symptom")[1][:400]
    )


def test_sensitivity_map_has_damping_slices(quick_run) -> None:
    """Issue 10, item 7: the third axis of the map, the lowest mode's damping, in
    slices (x0.5, x1, x2 by default); each slice a campaign pair on the same seeks."""
    from vsme.config.loader import default_config

    out, res = quick_run
    sl = res["sensitivity"]["damping"]
    rp = default_config().reproduce
    assert [d["factor"] for d in sl] == sorted({1.0, *rp.sensitivity_damping})
    for d in sl:
        assert d["seeks"] == rp.quick_sensitivity_damping_seeks
        for est in ("conventional", "vsme"):
            f = d[est]["failures"]
            assert 0 <= f <= d["seeks"] and d[est]["ci95"][0] <= f / d["seeks"] <= d[est]["ci95"][1]
            assert (out / res["sensitivity"]["campaigns"][f"damping{d['factor']:g}-{est}"]["dir"]).is_dir()
        assert d["vsme"]["failures"] - d["conventional"]["failures"] == d["vsme_only"] - d["conventional_only"]
        assert 0.0 <= d["p_vsme_worse"] <= 1.0
    one = next(d for d in sl if d["factor"] == 1.0)
    assert all(d["damping"] == pytest.approx(one["damping"] * d["factor"]) and d["mode_hz"] == one["mode_hz"]
               for d in sl)


def test_the_failure_definitions_are_side_by_side(quick_run) -> None:
    """The headline off-track test and the fixed-interval window test on the same seeks,
    in one table with the numbers of results.json (a fixed-interval failure rate far above
    the headline one is explained, not left to look like a contradiction)."""
    out, res = quick_run
    md = (out / "report.md").read_text(encoding="utf-8")
    assert "The failure definitions of this section, side by side" in md
    rs = res["random_seek"]
    w = rs["windows_tracks"].index(rs["criterion"]["window_tracks"])
    section = md[md.index("side by side"):]
    for cond, d in rs["conditions"].items():
        for est in ("conventional", "vsme"):
            s = d[est]
            row = f"| {cond.replace('_', ' ')} | {'VSME' if est == 'vsme' else 'conventional'} | "
            line = next(ln for ln in section.splitlines() if ln.startswith(row))
            assert f"{s['off_track_probability']:.3f}" in line and f"{s['window_curve'][w]:.3f}" in line, line


def test_the_robustness_matrix_is_printed(quick_run) -> None:
    """Issue 17: ``vsme reproduce`` prints the robustness matrix it writes under
    ``robustness``: a line per cell with both controllers' failures of the same seeks,
    then the worst cell of each."""
    from vsme.cli.reproduce_cmd import robustness_lines

    rb = quick_run[1]["robustness"]
    lines = robustness_lines(rb)
    assert len(lines) == 2 + len(rb["cells"]) + 3
    for c, line in zip(rb["cells"], lines[2:], strict=False):
        assert line.split()[:3] == c["label"].split()
        n = c["seeks"]
        assert f"{c['conventional']['failures']}/{n} " in line and f"{c['vsme']['failures']}/{n} " in line
        assert line.endswith("yes" if c["passes"] else "no")
    assert rb["worst"]["label"] in lines[-3] and rb["worst_conventional"]["label"] in lines[-2]


def test_track_following_answers_the_papers_question(quick_run) -> None:
    """Issue 18: the track-following section on the default drive (seek engine, the
    standard disturbance set): every controller at every gain factor and temperature of
    [design_population], the discontinuous term's paired cost, the budget and the
    answer printed and in the report."""
    out, res = quick_run
    tf = res["track_following"]
    n = len(tf["controllers"]) * len(tf["gain_factors"]) * len(tf["temperatures"])
    assert len(tf["cells"]) == n and tf["engine"] == "seek"
    assert all(c["status"] == "ok" and c["three_sigma_pct"] > 0 for c in tf["cells"]) and tf["valid"]
    # the preset's gamma is 0: Eq. 42's term vanishes and its records are the integral
    # observer's exactly; Eq. 41's term is in the loop and moves every cell
    assert tf["gamma"] == 0.0
    for c in tf["costs"]:
        if c["controller"] == "eq42":
            assert c["cost_pct"] == 0.0
        if c["controller"] == "eq41":
            assert c["cost_pct"] != 0.0 and c["interval_pct"][0] < c["cost_pct"] < c["interval_pct"][1]
    # the budget: each source alone on the seek engine within 5 % of the linear loop's
    # Lyapunov value for every controller whose loop is linear but for the converters and
    # the friction (Eq. 41's term is not linear: the analytic budget is of its linear part)
    for label, b in tf["budget"].items():
        assert b["quantisers"]["analytic_pct"] is None and b["quantisers"]["simulated_pct"] > 0
        if label == "eq41":
            continue
        for src in tf["sources"]:
            assert b[src]["simulated_pct"] == pytest.approx(b[src]["analytic_pct"], rel=0.05), (label, src)
    md = (out / "report.md").read_text(encoding="utf-8")
    assert "Track following: does the discontinuous term cost TMR?" in md and "**Answer.**" in md
    assert {f["file"] for f in res["figures"] if f["section"] == "track_following"} == {
        "follow_population.png", "follow_spectrum.png", "follow_sensitivity.png", "follow_budget.png",
        "follow_gamma.png"}
