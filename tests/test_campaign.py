"""Tests of resumable campaigns (vsme.campaign): populations, chunks, resume, summary, CLI.

The central property: a campaign's table is a pure function of (config, seed,
seek id), so it is identical, row for row, for any number of workers, any chunk
size, and any interruption followed by ``--resume``. Sizes are tiny (a few hundred
short seeks); the engine itself is tested elsewhere.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.stats import binomtest

from vsme._errors import ConfigError, ParameterError
from vsme.campaign import store
from vsme.campaign.runner import read_table, run_campaign
from vsme.campaign.summary import distance_edges
from vsme.campaign.worker import COLUMNS, CampaignSystem
from vsme.cli.main import main
from vsme.config.loader import default_config, parse_config, preset_toml
from vsme.simulate.kernel import METRICS
from vsme.simulate.population import PARAM_COLUMNS, Population
from vsme.stats import ValueCounter, clopper_pearson, paired_worse_pvalue

# short seeks (<= 2000 tracks, 3 ms after the reference) and a wide off-track window,
# so that failures are neither all nor none
FAST = {"population": {"distance_max_tracks": 2000.0, "gain_factor": [0.8, 1.2], "temperature": "mixed"},
        "seek": {"post_seek_s": 3e-3, "off_track_timeout_s": 2e-3, "off_track_window_tracks": 0.03}}
SEEKS, SEED = 600, 5


def _toml(d: dict) -> str:
    lines = []
    for sec, kv in d.items():
        lines.append(f"[{sec}]")
        for k, v in kv.items():
            lines.append(f"{k} = {json.dumps(v)}")
    return "\n".join(lines) + "\n"


@pytest.fixture(scope="module")
def cfg():
    return parse_config(FAST)


@pytest.fixture(scope="module")
def reference(cfg, tmp_path_factory):
    out = tmp_path_factory.mktemp("ref") / "c"
    res = run_campaign(cfg, seeks=SEEKS, seed=SEED, out=out, workers=1, chunk_size=100)
    return out, res, read_table(out)


# ------------------------------------------------------------------ population
def test_population_default_is_the_papers_random_seek_experiment():
    pop = Population.from_config(parse_config({}))
    assert (pop.distance, pop.distance_min, pop.distance_max, pop.direction) == ("uniform", 1.0, 70000.0, "random")
    assert (pop.temperature, pop.gain_factor, pop.estimator, pop.law) == ("special", (1.0, 1.0), "vsme", "eq42")
    p = pop.draw(0, 0, 20000)
    d = p["distance_tracks"]
    assert np.all(d == np.round(d)) and np.abs(d).min() >= 1 and np.abs(d).max() <= 70000
    assert 0.48 < np.mean(d > 0) < 0.52
    assert 0.48 < np.mean(np.abs(d) < 35000) < 0.52
    assert np.all(p["temperature_scale"] == parse_config({}).drive.special_scale)


def test_population_draws_depend_on_seek_id_only(cfg):
    pop = Population.from_config(cfg)
    whole = pop.draw(7, 0, 500)
    parts = [pop.draw(7, a, b) for a, b in ((0, 37), (37, 38), (38, 500))]
    for c in ("seek_id",) + PARAM_COLUMNS:
        np.testing.assert_array_equal(whole[c], np.concatenate([p[c] for p in parts]))
    other = pop.draw(8, 0, 500)
    assert not np.array_equal(whole["distance_tracks"], other["distance_tracks"])
    # mixed temperature: both conditions present, gain inside its range
    assert set(np.unique(whole["temperature_scale"])) == {1.0, cfg.drive.special_scale}
    assert whole["gain_factor"].min() >= 0.8 and whole["gain_factor"].max() <= 1.2


def test_population_rejects_inconsistent_ranges():
    with pytest.raises(ConfigError, match="population.gain_factor"):
        Population.from_config(parse_config({"population": {"gain_factor": [1.2, 0.8]}}))
    with pytest.raises(ConfigError, match="population.gain_factor"):
        Population.from_config(parse_config({"population": {"gain_factor": [0.0, 1.0]}}))
    with pytest.raises(ConfigError, match="distance_min_tracks"):
        Population.from_config(parse_config({"population": {"distance_min_tracks": 10.5, "distance_max_tracks": 10.7}}))
    with pytest.raises(ConfigError, match="population.estimator"):
        parse_config({"population": {"estimator": "kalman"}})


def test_preset_documents_the_campaign_sections():
    text = preset_toml()
    assert "[population]" in text and "[tune]" in text and "# distance_max_tracks = " in text
    assert "stroke_tracks = 70000.0" in text  # [drive]: the default longest seek of a population


def test_table_has_seek_id_params_and_every_engine_metric(reference):
    _, _, table = reference
    assert table.column_names == list(COLUMNS)
    assert table.column_names[0] == "seek_id"
    assert set(METRICS) <= set(table.column_names)
    np.testing.assert_array_equal(table.column("seek_id").to_numpy(), np.arange(SEEKS))
    off = table.column("off_track").to_numpy()
    assert 0 < off.sum() < SEEKS  # the fixture is informative


def test_rows_equal_a_direct_engine_run(cfg, reference):
    _, _, table = reference
    ctx = CampaignSystem.build(cfg)
    cols = ctx.simulate(SEED, 250, 260)
    sub = table.slice(250, 10)
    for name in COLUMNS:
        np.testing.assert_array_equal(sub.column(name).to_numpy(), cols[name], err_msg=name)


# ------------------------------------------------------------------ invariance
def test_same_table_for_two_workers_and_other_chunk_sizes(cfg, reference, tmp_path):
    _, _, ref = reference
    r2 = run_campaign(cfg, seeks=SEEKS, seed=SEED, out=tmp_path / "w2", workers=2, chunk_size=64)
    assert r2.summary["throughput"]["last_session"]["backend"] == "threads"
    assert read_table(tmp_path / "w2").equals(ref)
    run_campaign(cfg, seeks=SEEKS, seed=SEED, out=tmp_path / "c250", workers=1, chunk_size=250)
    assert read_table(tmp_path / "c250").equals(ref)
    assert r2.summary["off_track"] == reference[1].summary["off_track"]


def test_a_local_campaign_designs_its_system_once(cfg, tmp_path, monkeypatch):
    """``run_campaign`` builds the system to validate the configuration; its local workers
    (threads of this process) run on that build instead of designing it again."""
    from collections import OrderedDict

    from vsme.campaign import worker

    monkeypatch.setattr(worker, "_CACHE", OrderedDict())
    built = []
    build = worker.CampaignSystem.build.__func__

    def counted(cls, c):
        built.append(c)
        return build(cls, c)

    monkeypatch.setattr(worker.CampaignSystem, "build", classmethod(counted))
    run_campaign(cfg, seeks=64, seed=SEED, out=tmp_path / "once", workers=2, chunk_size=16, progress=False)
    assert len(built) == 1


def test_interrupted_then_resumed_equals_uninterrupted(cfg, reference, tmp_path):
    _, _, ref = reference
    out = tmp_path / "int"
    seen = []

    def stop_after_two(a, b):
        seen.append((a, b))
        if len(seen) == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_campaign(cfg, seeks=SEEKS, seed=SEED, out=out, workers=1, chunk_size=100, on_chunk=stop_after_two)
    assert len(list(store.iter_chunk_files(out))) == 2
    m = store.read_manifest(out)
    assert m["sessions"][-1]["interrupted"] and len(m["chunks"]) == 2
    res = run_campaign(cfg, seeks=SEEKS, seed=SEED, out=out, workers=1, resume=True)
    assert (res.chunks_reused, res.chunks_computed) == (2, 4)
    assert read_table(out).equals(ref)
    assert res.summary["off_track"] == reference[1].summary["off_track"]


def test_kill_9_then_resume_equals_uninterrupted(tmp_path):
    """A real ``kill -9`` of the CLI mid-campaign, then ``--resume``."""
    conf = {"population": {"distance_max_tracks": 2000.0}, "seek": {"post_seek_s": 2e-2}}
    path = tmp_path / "slow.toml"
    path.write_text(_toml(conf))
    out = tmp_path / "killed"
    n, chunk = 16000, 400
    cmd = [sys.executable, "-m", "vsme", "campaign", str(path), "--seeks", str(n), "--seed", "3", "--out", str(out),
           "--workers", "1", "--chunk-size", str(chunk), "--quiet"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if len(list(store.iter_chunk_files(out))) >= 3:
            break
        time.sleep(0.005)
    killed = proc.poll() is None
    if killed:
        os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    partial = len(list(store.iter_chunk_files(out)))
    if not killed or partial >= n // chunk:
        pytest.skip("the campaign finished before it could be killed")
    assert main(cmd[3:-1] + ["--resume", "--quiet"]) == 0
    ref_out = tmp_path / "whole"
    run_campaign(parse_config(conf), seeks=n, seed=3, out=ref_out, workers=1, chunk_size=chunk)
    assert read_table(out).equals(read_table(ref_out))


def test_resume_extends_a_campaign(cfg, reference, tmp_path):
    _, _, ref = reference
    out = tmp_path / "ext"
    run_campaign(cfg, seeks=250, seed=SEED, out=out, workers=1, chunk_size=100)  # last chunk is 200..250
    res = run_campaign(cfg, seeks=SEEKS, seed=SEED, out=out, workers=1, resume=True)
    assert (res.chunks_reused, res.chunks_computed) == (2, 4)
    assert read_table(out).equals(ref)
    with pytest.raises(ParameterError, match="not shrink"):
        run_campaign(cfg, seeks=100, seed=SEED, out=out, workers=1, resume=True)


# ------------------------------------------------------------------ refusals
def test_resume_with_changed_config_is_refused(tmp_path, capsys):
    conf = tmp_path / "a.toml"
    conf.write_text(_toml(FAST))
    out = tmp_path / "c"
    base = ["campaign", str(conf), "--seeks", "50", "--seed", "1", "--out", str(out), "--workers", "1", "--quiet"]
    assert main(base) == 0
    capsys.readouterr()
    changed = {**FAST, "vsm": {"gamma": 0.7}}
    conf.write_text(_toml(changed))
    assert main(base + ["--resume"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    preset_gamma = default_config().vsm.gamma
    assert "different configuration or seed" in err[0] and f"vsm.gamma: stored {preset_gamma}, now 0.7" in err[0]
    conf.write_text(_toml(FAST))
    assert main(base[:5] + ["2"] + base[6:] + ["--resume"]) == 2
    assert "seed: stored 1, now 2" in capsys.readouterr().err
    assert main(base) == 2  # no --resume on an existing campaign
    assert "already holds a campaign; pass --resume" in capsys.readouterr().err
    assert main(base + ["--resume", "--chunk-size", "7"]) == 2
    assert "--chunk-size" in capsys.readouterr().err
    assert main(base + ["--resume"]) == 0  # same config and seed: fine


def test_bad_options_exit_2_with_one_line(tmp_path, capsys):
    out = str(tmp_path / "x")
    cases = [
        (["campaign", "--seeks", "0", "--out", out], "--seeks: must be >= 1"),
        (["campaign", "--seeks", "10", "--out", out, "--workers", "2", "--scheduler", "tcp://127.0.0.1:1"],
         "--workers: cannot be combined with --scheduler"),
        (["campaign", "--seeks", "10", "--out", out, "--workers", "0"], "--workers: must be >= 1"),
        (["campaign", "--seeks", "10", "--out", out, "--chunk-size", "0"], "--chunk-size: must be >= 1"),
        (["campaign", "--seeks", "ten", "--out", out], "invalid integer value"),
    ]
    for argv, msg in cases:
        assert _exit_code(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and msg in err[0], (argv, err)
    bad = tmp_path / "bad.toml"
    bad.write_text("[population]\ndistanse = 'uniform'\n")
    assert main(["campaign", str(bad), "--seeks", "10", "--out", out]) == 2
    assert "did you mean 'distance'" in capsys.readouterr().err
    assert not Path(out).exists()


def _exit_code(argv: list[str]) -> int:
    """``main(argv)``, with argparse's usage errors (SystemExit) as exit codes."""
    try:
        return main(argv)
    except SystemExit as exc:
        return int(exc.code)


def test_out_must_be_new_or_empty(cfg, tmp_path):
    (tmp_path / "junk.txt").write_text("x")
    with pytest.raises(ConfigError, match="not empty"):
        run_campaign(cfg, seeks=10, out=tmp_path, workers=1)
    with pytest.raises(ParameterError, match="--seeks"):
        run_campaign(cfg, seeks=0, out=tmp_path / "n", workers=1)


# ------------------------------------------------------------------ corrupt chunks
def _copy_campaign(src: Path, dst: Path) -> None:
    import shutil

    shutil.copytree(src, dst)


def test_corrupt_and_partial_chunks_are_recomputed_never_counted(cfg, reference, tmp_path, capsys):
    src, ref_res, ref = reference
    out = tmp_path / "bad"
    _copy_campaign(src, out)
    files = [p for _, _, p in store.iter_chunk_files(out)]
    raw = files[1].read_bytes()
    files[1].write_bytes(raw[: len(raw) // 2])              # truncated Parquet
    files[3].write_bytes(b"PAR1" + b"\0" * 100)              # garbage with a Parquet magic
    files[4].unlink()                                        # missing
    # a valid Parquet file of the right range but another campaign (seed 6)
    foreign = tmp_path / "foreign"
    run_campaign(cfg, seeks=SEEKS, seed=SEED + 1, out=foreign, workers=1, chunk_size=100)
    (foreign / store.CHUNK_DIR / files[2].name).replace(files[2])
    # a leftover temporary file of a killed writer
    # (the name atomic_write gives it: mkstemp's 8 characters of [a-z0-9_])
    (out / store.CHUNK_DIR / ".chunk-000000000100-000000000200.parquet.k3j9_x2a.tmp").write_bytes(b"partial")
    res = run_campaign(cfg, seeks=SEEKS, seed=SEED, out=out, workers=1, resume=True)
    reasons = dict(res.rejected)
    assert set(reasons) == {files[1].name, files[2].name, files[3].name}
    assert "unreadable" in reasons[files[1].name] and "another campaign" in reasons[files[2].name]
    assert (res.chunks_reused, res.chunks_computed) == (2, 4)
    assert read_table(out).equals(ref)
    assert res.summary["off_track"] == ref_res.summary["off_track"]
    assert res.summary["seeks"] == SEEKS
    assert not list((out / store.CHUNK_DIR).glob(".*tmp"))
    assert "recomputing it" in capsys.readouterr().err


def test_chunk_with_wrong_rows_is_rejected(reference, tmp_path):
    src, _, _ = reference
    p = next(store.iter_chunk_files(src))[2]
    t = pq.read_table(p)
    bad = tmp_path / "short.parquet"
    pq.write_table(t.slice(0, 50), bad)
    schema = t.schema
    assert store.validate_chunk(p, 0, 100, schema).ok
    chk = store.validate_chunk(bad, 0, 100, schema)
    assert not chk.ok and "50 rows" in chk.reason
    shifted = t.set_column(0, schema.field("seek_id"), pa.array(t.column("seek_id").to_numpy() + np.uint64(1)))
    pq.write_table(shifted.replace_schema_metadata(schema.metadata), bad)
    assert "seek ids" in store.validate_chunk(bad, 0, 100, schema).reason


def test_chunks_use_the_codec_and_a_zstd_chunk_of_before_still_verifies(cfg, reference, tmp_path):
    src, _, table = reference
    names = [p.name for _, _, p in store.iter_chunk_files(src)]
    meta = pq.ParquetFile(src / store.CHUNK_DIR / names[0]).metadata
    codecs = {meta.row_group(g).column(c).compression for g in range(meta.num_row_groups)
              for c in range(meta.num_columns)}
    assert codecs <= {"LZ4", "LZ4_RAW"}, codecs  # store.CHUNK_COMPRESSION = "lz4"
    # a chunk written by the earlier codec (zstd): same content, so the same checksum
    out = tmp_path / "c"
    _copy_campaign(src, out)
    p = out / store.CHUNK_DIR / names[0]
    t = pq.read_table(p)
    pq.write_table(t, p, compression="zstd", use_dictionary=False)
    m = pq.ParquetFile(p).metadata
    assert m.row_group(0).column(1).compression == "ZSTD"
    res = run_campaign(cfg, seeks=SEEKS, seed=SEED, out=out, workers=1, chunk_size=100, resume=True)
    assert res.chunks_reused == len(names) and res.chunks_computed == 0 and not res.rejected
    assert read_table(out).equals(table)


def test_atomic_write_leaves_no_partial_file_on_error(tmp_path):
    target = tmp_path / "f.json"
    with pytest.raises(ValueError):
        store.atomic_write_json(target, {"x": float("nan")})
    assert not target.exists() and list(tmp_path.iterdir()) == []


# ------------------------------------------------------------------ summary
def test_summary_matches_the_table(reference):
    out, res, table = reference
    s = json.loads((out / "summary.json").read_text())
    assert s == json.loads(json.dumps(res.summary))
    off = table.column("off_track").to_numpy()
    k = int(off.sum())
    ci = binomtest(k, SEEKS).proportion_ci(method="exact")
    assert s["off_track"]["failures"] == k
    np.testing.assert_allclose(s["off_track"]["ci95"], [ci.low, ci.high], rtol=1e-10)
    st_ = table.column("settle_time_s").to_numpy()
    for name, q in (("p50", 0.5), ("p99", 0.99), ("p99.9", 0.999)):
        v = float(np.quantile(st_, q, method="inverted_cdf"))
        assert s["settle_time_s"][name] == (v if np.isfinite(v) else None)
    assert s["settle_time_s"]["not_settled"] == int(np.isinf(st_).sum())
    status = table.column("status").to_numpy()
    assert [s["status"][k] for k in ("ok", "saturated", "diverged")] == [int((status == i).sum()) for i in range(3)]
    for by in ("distance_tracks", "gain_factor", "temperature"):
        rows = s["off_track_by"][by]
        assert sum(r["seeks"] for r in rows) == SEEKS and sum(r["failures"] for r in rows) == k
    labels = {r["label"] for r in s["off_track_by"]["temperature"]}
    assert labels == {"normal", "special"}
    d = np.abs(table.column("distance_tracks").to_numpy())
    first = s["off_track_by"]["distance_tracks"][0]
    assert (first["lo"], first["hi"]) == (1.0, 10.0) and first["seeks"] == int((d < 10).sum())
    assert s["throughput"]["seeks_per_s"] > 0
    html = (out / "summary.html").read_text()
    assert "Off-track probability" in html and "95 %" in html and "<table>" in html


def test_distance_bins_are_decades():
    pop = Population.from_config(parse_config({}))
    np.testing.assert_array_equal(distance_edges(pop), [1, 10, 100, 1000, 10000, 70000])


def test_clopper_pearson_equals_scipy():
    for k, n in ((0, 10), (3, 10), (10, 10), (1, 1000), (517, 1000)):
        ci = binomtest(k, n).proportion_ci(method="exact")
        np.testing.assert_allclose(clopper_pearson(k, n), (ci.low, ci.high), rtol=1e-9, atol=1e-15)
    assert clopper_pearson(0, 0) == (0.0, 1.0)


def test_paired_test():
    a = np.array([1, 1, 1, 1, 1, 1, 0, 0], bool)
    b = np.zeros(8, bool)
    assert paired_worse_pvalue(a, b) == pytest.approx(0.5**6)
    assert paired_worse_pvalue(b, a) == 1.0
    assert paired_worse_pvalue(a, a) == 1.0


@settings(max_examples=60, deadline=None)
@given(st.lists(st.sampled_from([0.5, 1.0, 1.25, 2.0, 3.0, float("inf")]), min_size=1, max_size=300),
       st.integers(1, 7))
def test_value_counter_quantiles_equal_numpy(values, pieces):
    c = ValueCounter()
    for part in np.array_split(np.array(values), pieces):
        c.add(part)
    qs = [0.0, 0.01, 0.07, 0.5, 0.99, 0.999, 1.0]
    expect = [float(np.quantile(np.array(values), q, method="inverted_cdf")) for q in qs]
    assert c.quantiles(qs) == expect
