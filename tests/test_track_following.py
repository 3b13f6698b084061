"""The track-following experiment of ``vsme reproduce`` (:mod:`vsme.experiments.track_following`)
on a drive that is not the default, and its paired cost."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from vsme.config import load_config
from vsme.experiments.context import make_context
from vsme.experiments.track_following import CONTROLLERS, paired_cost, run_track_following
from vsme.report.document import Document
from vsme.report.follow_sections import follow_answer, follow_sections

ROOT = Path(__file__).resolve().parents[1]


def test_paired_cost_is_the_mean_ratio_with_its_t_interval():
    c = paired_cost([1.1, 1.2, 1.3], [1.0, 1.0, 1.0])
    assert c["cost_pct"] == pytest.approx(20.0)
    # Student t, 2 degrees of freedom: 4.303 x 0.1 / sqrt(3)
    half = 4.302652729911275 * 0.1 / np.sqrt(3.0) * 100.0
    assert c["interval_pct"] == pytest.approx([20.0 - half, 20.0 + half])
    assert paired_cost([1.0, float("nan")], [1.0, 1.0]) == {"cost_pct": None, "interval_pct": None}
    assert paired_cost([1.0], [1.0])["interval_pct"] is None


def test_on_the_nss_benchmark_drive():
    """The IEEJ / NSS HDD benchmark ver. 1.0's single-stage plant (M. Hirata, T. Hara,
    2007; examples/nss.toml cites its source), with its own automatic design, three
    gain factors, short records: every cell runs on the seek engine and the report
    section answers from the numbers."""
    cfg = load_config(ROOT / "examples" / "nss.toml").with_overrides(
        design_population={"gain_factor": [0.8, 1.2], "gain_points": 3},
        follow={"duration_s": 0.06, "settle_s": 0.01}, reproduce={"quick_follow_records": 2,
                                                                   "gamma_grid": [0.0, 2.0]})
    ctx = make_context(cfg, quick=True)
    tf = run_track_following(ctx)
    assert tf["gain_factors"] == [0.8, 1.0, 1.2] and tf["records"] == 2
    assert len(tf["cells"]) == len(CONTROLLERS) * 3 * len(tf["temperatures"])
    assert all(c["status"] in ("ok", "saturated", "diverged") for c in tf["cells"])
    ok = [c for c in tf["cells"] if c["status"] == "ok"]
    assert ok and all(c["three_sigma_pct"] > 0 for c in ok)
    assert [s["gamma"] for s in tf["gamma_sweep"]] == [0.0, 2.0] * len(tf["temperatures"])
    doc = Document("t")
    follow_sections(doc, {"track_following": tf, "figures": []})
    assert doc.blocks[0] == ("h", (1, "Track following: does the discontinuous term cost TMR?"))
    text = follow_answer(tf)
    assert "Eq. 41" in text and "%" in text
