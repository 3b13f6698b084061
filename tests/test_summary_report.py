"""The campaign summary as a servo engineer reads it: settle-time quantiles per
distance decade, the distance distribution, the figures and the page (vsme.campaign.summary)."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
from _campaigns import rewrite, run

from vsme._errors import ConfigError
from vsme.campaign import store
from vsme.campaign.reader import iter_batches, open_campaign
from vsme.campaign.runner import read_table
from vsme.campaign.summary import (
    CURVE_BINS_PER_DECADE,
    ERROR_EDGES_TRACKS,
    FIGURES,
    curve_edges,
    distance_edges,
    summarize,
)
from vsme.config.loader import parse_config
from vsme.simulate.population import Population

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def camp(tmp_path_factory):
    out = run(tmp_path_factory.mktemp("s") / "c", "vsme", seeks=400, seed=2, chunk_size=90)
    return out, json.loads((out / "summary.json").read_text()), read_table(out)


def test_settle_quantiles_per_distance_decade(camp):
    _, s, t = camp
    d = np.abs(t.column("distance_tracks").to_numpy())
    st = t.column("settle_time_s").to_numpy()
    rows = s["off_track_by"]["distance_tracks"]
    assert [(r["lo"], r["hi"]) for r in rows] == [(1, 10), (10, 100), (100, 1000), (1000, 2000)]
    for r in rows:
        m = (d >= r["lo"]) & ((d < r["hi"]) if r["hi"] < 2000 else (d <= r["hi"]))
        assert r["seeks"] == int(m.sum()) > 0
        for name, q in (("p50", 0.5), ("p99", 0.99), ("p99.9", 0.999)):
            v = float(np.quantile(st[m], q, method="inverted_cdf"))
            assert r["settle_time_s"][name] == (v if np.isfinite(v) else None)
        assert r["settle_time_s"]["not_settled"] == int(np.isinf(st[m]).sum())
    assert len({r["settle_time_s"]["p50"] for r in rows}) == len(rows)  # the decades differ


def test_distance_distribution_is_stated(camp):
    out, s, _ = camp
    dd = s["distance_distribution"]
    assert (dd["law"], dd["min_tracks"], dd["max_tracks"], dd["whole_tracks"]) == ("log_uniform", 1.0, 2000.0, True)
    assert dd["text"].startswith("|distance| log-uniform on [1, 2000] tracks, rounded to whole tracks, random")
    assert dd["text"] in (out / "summary.html").read_text()


def test_curve_and_failure_histograms_account_for_every_seek(camp):
    _, s, t = camp
    rows = s["off_track_curve"]["rows"]
    assert s["off_track_curve"]["bins_per_decade"] == CURVE_BINS_PER_DECADE
    assert (
        sum(r["seeks"] for r in rows) == s["seeks"] and sum(r["failures"] for r in rows) == s["off_track"]["failures"]
    )
    edges = [r["lo"] for r in rows] + [rows[-1]["hi"]]
    assert {1.0, 10.0, 100.0, 1000.0, 2000.0} <= set(edges)
    off = t.column("off_track").to_numpy()
    assert 0 < off.sum() < off.size
    fin = np.abs(t.column("final_error_tracks").to_numpy()[off])
    h = s["failures"]["final_error_abs_tracks"]
    assert h["counts"] == np.histogram(fin, bins=ERROR_EDGES_TRACKS)[0].tolist()
    assert sum(h["counts"]) + h["below"] + h["above"] + h["non_finite"] == int(off.sum())
    pk = t.column("off_track_peak_tracks").to_numpy()[off]
    assert s["failures"]["peak_error_tracks"]["counts"] == np.histogram(pk, bins=ERROR_EDGES_TRACKS)[0].tolist()
    assert s["failures"]["scatter_seeks"] == int(off.sum())


def test_figures_beside_the_page(camp):
    out, s, _ = camp
    files = [f["file"] for f in s["figures"]]
    # the robustness matrix (gain bin x temperature x decade) too: the campaign's gains and temperatures vary
    assert files == [FIGURES[k] for k in ("distance", "settle", "conditions", "cells", "failures")]
    html = (out / "summary.html").read_text()
    for f in files:
        assert (out / f).read_bytes()[:8] == PNG
        assert f'<img src="{f}"' in html
    assert s["fingerprint"] in html and "population.distance = &quot;log_uniform&quot;" in html
    assert "settle p50" in html and "<table>" in html


def test_no_conditions_or_failures_figure_when_there_is_nothing_to_show(tmp_path):
    out = run(tmp_path / "c", "conventional", seeks=60, population={"gain_factor": [1.0, 1.0], "temperature": "normal"},
              seek={"off_track_window_tracks": 5.0})
    s = json.loads((out / "summary.json").read_text())
    assert s["off_track"]["failures"] == 0
    assert [f["key"] for f in s["figures"]] == ["distance", "settle"]
    assert not (out / FIGURES["conditions"]).exists() and not (out / FIGURES["failures"]).exists()
    assert "No seek failed." in (out / "summary.html").read_text()


def test_figure_names_are_the_ones_the_store_proves_its_own():
    from vsme.campaign.compare import FIGURES as COMPARE_FIGURES

    assert set(FIGURES.values()) | set(COMPARE_FIGURES.values()) == store.FIGURE_FILES


def test_a_settle_cdf_of_seeks_that_never_settled_says_so_without_a_warning(tmp_path, recwarn):
    from vsme.report._style import drawn_by_vsme, png_text
    from vsme.report.campaign_figures import fig_settle_cdf

    never = [{"label": "all seeks", "values": [np.inf], "counts": [300], "bold": True, "quantiles": {"p50": None}},
             {"label": "1000 - 10000 tracks", "values": [np.inf], "counts": [41]}]
    fig_settle_cdf(never, tmp_path / "cdf.png", title="none settled")
    assert not [w for w in recwarn if "legend" in str(w.message)], [str(w.message) for w in recwarn]
    assert drawn_by_vsme(tmp_path / "cdf.png") and png_text(tmp_path / "cdf.png")["Source"] == "vsme"


def test_summary_streams_in_batches(camp):
    out, s, t = camp
    c = open_campaign(out)
    batches = list(iter_batches(c, ["off_track"], batch_rows=37))
    assert max(b["seek_id"].size for b in batches) == 37
    ids = np.concatenate([b["seek_id"] for b in batches])
    np.testing.assert_array_equal(ids, np.arange(400))
    np.testing.assert_array_equal(np.concatenate([b["off_track"] for b in batches]), t.column("off_track").to_numpy())
    m = store.read_manifest(out)
    assert {k: v for k, v in summarize(out, m).items() if k != "throughput"} == {
        k: v for k, v in s.items() if k not in ("throughput", "figures")}


def test_a_nan_settle_time_is_refused_not_counted(camp, tmp_path):
    out, _, _ = camp

    def nan(cols):
        cols["settle_time_s"][5] = np.nan

    bad = rewrite(out, tmp_path / "nan", nan, chunk_size=90, estimator="vsme")
    with pytest.raises(ConfigError, match="seek 5 .* NaN settle time"):
        summarize(bad, store.read_manifest(bad))


def test_curve_edges_contain_the_decades():
    for d in ({}, {"distance_min_tracks": 3.0, "distance_max_tracks": 700.0}):
        pop = Population.from_config(parse_config({"population": d}))
        ce = curve_edges(pop)
        assert set(distance_edges(pop)) <= set(ce) and np.all(np.diff(ce) > 0)
        assert ce[0] == pop.distance_min and ce[-1] == pop.distance_max
        assert 4 <= np.diff(np.log10(ce)).size / np.log10(ce[-1] / ce[0]) <= CURVE_BINS_PER_DECADE + 1
    one = Population.from_config(parse_config({"population": {"distance_max_tracks": 1.0}}))
    assert curve_edges(one).tolist() == distance_edges(one).tolist() == [1.0, 1.0]  # a single distance: one bin


def test_incomplete_campaign_is_named(camp, tmp_path):
    out, _, _ = camp
    c = tmp_path / "inc"
    shutil.copytree(out, c)
    next(store.iter_chunk_files(c))[2].unlink()
    with pytest.raises(ConfigError, match="incomplete .*1 of 5 chunk files missing"):
        open_campaign(c)
