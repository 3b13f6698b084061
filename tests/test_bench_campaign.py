"""The campaign stage of ``vsme bench`` (:mod:`vsme.campaign.bench`) and the threads backend
its campaigns run on (:class:`vsme.campaign.backend.LocalThreads`). No timing is asserted:
the figures are checked for what they are made of, never for how fast the machine is."""

from __future__ import annotations

import json

import numba
import numpy as np
import pytest

from vsme import ParameterError
from vsme.campaign.backend import LocalThreads, make_backend
from vsme.campaign.bench import (
    BENCH_POPULATION,
    EFFICIENCY_TARGET,
    LOAD_SEEKS,
    MAX_CAMPAIGN_SEEKS,
    MIN_CAMPAIGN_SEEKS,
    bench_config,
    campaign_bench,
    check_campaign_seeks,
    remove_campaign,
)
from vsme.campaign.runner import read_table, run_campaign
from vsme.campaign.verify import verify_campaign
from vsme.campaign.worker import THREAD_SAFE_LAYERS, ChunkTask
from vsme.cli.main import main


@pytest.mark.parametrize("bad", [-1, 1, MIN_CAMPAIGN_SEEKS - 1, MAX_CAMPAIGN_SEEKS + 1, 1e6, "1000", True, None])
def test_bad_campaign_seeks_name_the_option(bad):
    with pytest.raises(ParameterError, match="--campaign-seeks"):
        check_campaign_seeks(bad)


def test_campaign_seeks_zero_or_in_range():
    assert check_campaign_seeks(0) == 0
    assert check_campaign_seeks(MIN_CAMPAIGN_SEEKS) == MIN_CAMPAIGN_SEEKS
    assert check_campaign_seeks(MAX_CAMPAIGN_SEEKS) == MAX_CAMPAIGN_SEEKS
    with pytest.raises(ParameterError, match="--campaign-seeks"):
        campaign_bench(0)


def test_the_bench_population_is_the_bench_seek():
    cfg = bench_config()
    assert cfg.population.distance_min_tracks == cfg.population.distance_max_tracks == 8.0
    assert cfg.population.direction == "forward" and cfg.population.temperature == "normal"
    assert BENCH_POPULATION["distance_max_tracks"] == 8.0


@pytest.fixture(scope="module")
def staged(tmp_path_factory):
    root = tmp_path_factory.mktemp("bench-root")
    stages: list[str] = []
    out = campaign_bench(2000, repeats=1, root=root, progress=stages.append)
    return root, out, stages


def test_stage_writes_verifiable_campaigns_and_removes_them(staged):
    root, out, stages = staged
    assert out["campaign_verified"] is True
    for run in out["campaign_runs"].values():
        assert run["verified"] is True and "intact" in run["verification"]
        assert run["backend"] == "threads" and run["workers"] == 2
    assert out["campaign_left_files"] == []
    assert list(root.iterdir()) == []  # the temporary directory and everything in it are gone
    assert any("2000 seeks on 2 workers" in s for s in stages) and any("500 seeks" in s for s in stages)


def test_stage_figures_are_made_of_their_parts(staged):
    _, out, _ = staged
    full, quarter = out["campaign_runs"]["full"], out["campaign_runs"]["quarter"]
    assert (full["seeks"], quarter["seeks"]) == (2000, 500)
    assert out["campaign_workload"]["steps_per_seek"] > 0
    assert out["campaign_seeks_per_s"] == pytest.approx(full["seeks"] / full["compute_s"])
    assert out["campaign_efficiency"] == pytest.approx(out["campaign_seeks_per_s"] / (2 * out["engine_seeks_per_s"]))
    assert out["campaign_cpu_efficiency"] == pytest.approx(out["engine_cpu_s_per_seek"] * 2000 / full["cpu_s"])
    assert out["campaign_meets_target"] == (out["campaign_efficiency"] >= EFFICIENCY_TARGET)
    assert full["peak_rss_worker_mb"] is None  # the local workers are threads: no process was started
    peaks = [max(r["peak_rss_parent_mb"], r["peak_rss_worker_mb"] or 0.0) for r in (full, quarter)]
    assert out["campaign_peak_rss_mb"] == peaks[0] and out["campaign_rss_growth_mb"] == peaks[0] - peaks[1]
    assert len(out["engine_timings_s"]) == 2 and all(w > 0 and c > 0 for w, c in out["engine_timings_s"])
    # the efficiency is the machine's scaling times the path's (two engines side by side in between)
    side = out["engines_side_by_side_seeks_per_s"]
    if side is None:  # numba's threading layer runs one kernel at a time: nothing side by side
        assert out["engines_scaling"] is None and out["campaign_path_efficiency"] is None
    else:
        assert len(out["engines_side_by_side_timings_s"]) == 2
        assert side == pytest.approx(2 * 2000 / min(out["engines_side_by_side_timings_s"]))
        assert out["engines_scaling"] == pytest.approx(side / (2 * out["engine_seeks_per_s"]))
        assert out["campaign_path_efficiency"] == pytest.approx(out["campaign_seeks_per_s"] / side)
        assert out["engines_scaling"] * out["campaign_path_efficiency"] == pytest.approx(out["campaign_efficiency"])


def test_the_start_up_is_reported_apart_from_the_steady_path(staged):
    _, out, _ = staged
    full = out["campaign_runs"]["full"]
    assert full["chunks"] > 2  # more chunks than workers: a steady state to measure
    assert 0.0 < out["campaign_first_chunk_s"] <= full["total_s"]
    assert out["campaign_steady_seeks_per_s"] == full["steady_seeks_per_s"] > 0.0
    side = out["engines_side_by_side_seeks_per_s"]
    if side is None:
        assert out["campaign_steady_path_efficiency"] is None
    else:
        assert out["campaign_steady_path_efficiency"] == pytest.approx(out["campaign_steady_seeks_per_s"] / side)
    # the bench ran its engines first, so the campaigns' processes load every kernel from numba's cache
    assert out["campaign_kernels_compiled"] == 0
    text = "\n".join(_lines_of(out))
    assert f"first chunk on disk after {out['campaign_first_chunk_s']:.2f} s" in text and "WARNING" not in text
    warned = "\n".join(_lines_of(dict(out, campaign_kernels_compiled=3)))
    assert "WARNING: 3 kernel(s) compiled inside the campaign" in warned


def test_the_engine_load_is_measured_in_fresh_processes_and_set_against_the_window(staged):
    _, out, _ = staged
    loads = out["campaign_engine_loads"]
    assert len(loads) == 1  # repeats=1: one fresh process
    for ld in loads:
        assert ld["seeks"] == LOAD_SEEKS and ld["kernels_compiled"] == 0  # loaded from the cache the bench filled
        assert ld["load_s"] == pytest.approx(ld["first_s"] - ld["warm_s"])
        # a fresh process's first call does numba's set-up: far more than the warm call's work
        assert ld["first_s"] > ld["warm_s"] > 0.0
    assert out["campaign_engine_load_s"] == min(ld["load_s"] for ld in loads)
    assert out["campaign_engine_load_kernels_compiled"] == 0
    full = out["campaign_runs"]["full"]
    assert out["campaign_engine_load_share"] == pytest.approx(out["campaign_engine_load_s"] / full["compute_s"])
    text = "\n".join(_lines_of(out))
    assert (f"the engine's one-time load in a fresh process {out['campaign_engine_load_s']:.2f} s, "
            f"{100 * out['campaign_engine_load_share']:.1f} % of the campaign's window") in text
    assert "WARNING" not in text
    warned = "\n".join(_lines_of(dict(out, campaign_engine_load_kernels_compiled=2)))
    assert "WARNING: the load's processes compiled 2 kernel(s): the load times the compiler" in warned
    # a result without the figure (an older JSON) still prints its start-up line
    old = {k: v for k, v in out.items() if not k.startswith("campaign_engine_load")}
    assert "one-time load" not in "\n".join(_lines_of(old))


def test_a_failing_child_is_one_error_naming_it():
    from vsme import SimulationError
    from vsme.campaign import bench

    with pytest.raises(SimulationError, match=r"^the bench's campaign of many seeks failed \(ValueError: .*many"):
        bench._run_in_child(["many", "2", "unused"], "campaign of many seeks")


def _lines_of(out):
    from vsme.cli.bench_cmd import _campaign_lines

    target = {"efficiency_min": EFFICIENCY_TARGET}
    return _campaign_lines(dict(out, campaign_target=target, campaign_meets_target=False))


def test_kernels_compiled_counts_the_cache_misses_of_the_engine_modules(tmp_path, monkeypatch):
    import importlib.util
    import sys

    from vsme.campaign.bench import kernels_compiled

    (tmp_path / "fake_engine.py").write_text("import numba\n\n\n@numba.njit\ndef k(x):\n    return x + 1\n")
    spec = importlib.util.spec_from_file_location("fake_engine", tmp_path / "fake_engine.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    monkeypatch.setitem(sys.modules, "vsme.simulate.kernel", mod)  # stands in for an engine module
    before = kernels_compiled()
    assert mod.k(1) == 2  # no cache to load it from: compiled (a miss; nothing written to numba's cache)
    assert kernels_compiled() == before + 1
    assert mod.k(2) == 3  # the same signature again: nothing new
    assert kernels_compiled() == before + 1


def test_human_lines_judge_the_target(staged):
    from vsme.cli.bench_cmd import _campaign_lines

    _, out, _ = staged
    for eff, verdict in ((0.9, "met)"), (0.5, "NOT met")):
        o = dict(out, campaign_efficiency=eff, campaign_meets_target=eff >= EFFICIENCY_TARGET)
        text = "\n".join(_campaign_lines(o))
        assert f"efficiency {eff:.3f} (target >= 0.85: {verdict}" in text
        assert "verified: yes" in text and "removed: yes" in text
        if out["engines_side_by_side_seeks_per_s"] is not None:
            assert f"the campaign path's {out['campaign_path_efficiency']:.3f}" in text
    no_side = dict(out, engines_side_by_side_seeks_per_s=None)
    assert "engines side by side: not measured" in "\n".join(_campaign_lines(no_side))
    assert _campaign_lines({}) == ["  campaign           not run (--campaign-seeks 0)"]


def test_remove_campaign_leaves_what_it_did_not_write(tmp_path):
    out = tmp_path / "c"
    run_campaign(bench_config(), seeks=64, seed=1, out=out, workers=1)
    (out / "notes.txt").write_text("mine")
    (out / "chunks" / "extra.parquet").write_bytes(b"not vsme's")
    left = remove_campaign(out)
    assert sorted(p.name for p in left) == ["extra.parquet", "notes.txt"]
    assert sorted(p.name for p in out.rglob("*")) == ["chunks", "extra.parquet", "notes.txt"]
    clean = tmp_path / "d"
    run_campaign(bench_config(), seeks=64, seed=1, out=clean, workers=1)
    assert remove_campaign(clean) == [] and not clean.exists()


def test_cli_merges_the_stage_and_its_verdict(monkeypatch, capsys):
    import vsme.campaign.bench as cb
    import vsme.simulate.bench as sb

    seen = {}

    def fake_bench(**kw):
        return {"seeks": kw["n_seeks"], "targets": {}, "meets_targets": True}

    def fake_campaign(seeks, repeats, progress):
        progress("the campaign stage")
        seen.update(seeks=seeks, repeats=repeats)
        return {"campaign_efficiency": 0.5, "campaign_meets_target": False}

    monkeypatch.setattr(sb, "run_bench", fake_bench)
    monkeypatch.setattr(cb, "campaign_bench", fake_campaign)
    assert main(["bench", "--seeks", "3", "--campaign-seeks", "4000", "--repeats", "2", "--json", "--quiet"]) == 0
    got = json.loads(capsys.readouterr().out)
    assert seen == {"seeks": 4000, "repeats": 2}
    assert got["targets"]["campaign_efficiency_min"] == EFFICIENCY_TARGET and got["meets_targets"] is False


# ------------------------------------------------------------------ the threads backend
def test_threads_backend_runs_every_task_on_its_workers():
    bk = make_backend(3, None)
    assert isinstance(bk, LocalThreads) and bk.describe() == {"backend": "threads", "workers": 3}
    tasks = [ChunkTask("{}", 1, a, a + 1, "v") for a in range(7)]
    try:
        got = sorted(bk.imap_unordered(lambda t: (t.start, t.threads), iter(tasks)))
    finally:
        bk.close()
    # three threads with a chunk each on one numba thread, or one with every chunk on three
    assert got == [(a, 1 if bk.concurrent else 3) for a in range(7)]
    assert bk.concurrent == (numba.threading_layer() in THREAD_SAFE_LAYERS)


def test_threads_run_chunks_side_by_side_when_the_layer_allows():
    """Two chunks in flight at once on two threads: each waits for the other to start."""
    import threading

    bk = LocalThreads(2)
    if not bk.concurrent:
        pytest.skip(f"numba's threading layer {numba.threading_layer()} runs one kernel call at a time")
    barrier = threading.Barrier(2, timeout=30)
    try:
        got = sorted(bk.imap_unordered(lambda t: (barrier.wait(), t)[1], [1, 2, 3, 4]))
    finally:
        bk.close()
    assert got == [1, 2, 3, 4]


def test_threads_backend_passes_a_task_error_on():
    def boom(t):
        raise ValueError(f"task {t}")

    with LocalThreads(2) as bk, pytest.raises(ValueError, match="task [123]"):
        list(bk.imap_unordered(boom, [1, 2, 3]))


def test_two_threads_interrupted_then_resumed_equal_one_thread(tmp_path):
    cfg = bench_config().with_overrides(population={"distance_max_tracks": 40.0, "direction": "random"})
    ref = tmp_path / "ref"
    run_campaign(cfg, seeks=900, seed=3, out=ref, workers=1, chunk_size=300)
    out = tmp_path / "two"
    seen = []

    def stop(a, b):
        seen.append((a, b))
        if len(seen) == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_campaign(cfg, seeks=900, seed=3, out=out, workers=2, chunk_size=100, on_chunk=stop)
    res = run_campaign(cfg, seeks=900, seed=3, out=out, workers=2, chunk_size=100, resume=True)
    assert res.chunks_reused == 2 and res.chunks_computed == 7
    assert verify_campaign(out).ok
    a, b = read_table(ref), read_table(out)
    assert a.equals(b)
    assert 0 < int(np.sum(a.column("distance_tracks").to_numpy() < 0)) < 900  # both directions ran
