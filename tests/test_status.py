"""The engine's per-seek status as an enum: :class:`vsme.SeekStatus` everywhere.

Its members and codes, the kernels' integer constants, the checks that refuse a code
that is not a member (never clipped), and the meaning campaigns write into the
``status`` column's Parquet field metadata: present on a fresh chunk, accepted when
absent (chunks written before), refused when it declares another; a chunk whose
``status`` holds another code, with every checksum consistent, is refused by every
reader with exit 2 and one line naming the file and the column.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from _campaigns import rewrite, run

import vsme
from vsme._errors import ConfigError, ParameterError
from vsme.campaign import store
from vsme.campaign.runner import read_table
from vsme.campaign.summary import summarize
from vsme.campaign.worker import column_types
from vsme.cli.main import main
from vsme.simulate import status as st
from vsme.simulate.status import (
    STATUS_DIVERGED,
    STATUS_FIELD_METADATA,
    STATUS_NAMES,
    STATUS_OK,
    STATUS_SATURATED,
    STATUS_UNSETTLED,
    SeekStatus,
    check_status,
    check_status_metadata,
    count_status,
    describe,
)

SEEKS = 200
CHUNK = 100


# ------------------------------------------------------------------ the enum
def test_members_and_values() -> None:
    assert [(s.name, int(s)) for s in SeekStatus] == [("OK", 0), ("SATURATED", 1), ("DIVERGED", 2), ("UNSETTLED", 3)]
    assert [s.label for s in SeekStatus] == ["ok", "saturated", "diverged", "unsettled"]
    assert STATUS_NAMES == {0: "ok", 1: "saturated", 2: "diverged", 3: "unsettled"}
    assert st.STATUS_VALUES == "0=ok,1=saturated,2=diverged,3=unsettled"
    assert vsme.SeekStatus is SeekStatus and vsme.simulate.SeekStatus is SeekStatus
    for s in SeekStatus:
        assert describe(s).startswith(s.label + ": ") and describe(int(s)) == describe(s)
    with pytest.raises(ParameterError, match="4 is not a vsme.SeekStatus"):
        describe(4)


def test_the_kernels_constants_are_the_enums_codes() -> None:
    from vsme.simulate import kernel, loop, packing

    assert (STATUS_OK, STATUS_SATURATED, STATUS_DIVERGED, STATUS_UNSETTLED) == tuple(SeekStatus)
    assert all(type(c) is int for c in (STATUS_OK, STATUS_SATURATED, STATUS_DIVERGED, STATUS_UNSETTLED))
    # the names the scalar engine exported, importable from it as before
    assert (kernel.STATUS_OK, kernel.STATUS_SATURATED, kernel.STATUS_DIVERGED) == (0, 1, 2)
    assert kernel.METRICS is packing.METRICS and kernel.CHANNELS is packing.CHANNELS
    assert kernel.Plant is packing.Plant and kernel.make_batch is packing.make_batch
    assert kernel.write_metrics is packing.write_metrics is loop.write_metrics
    assert (loop._OK, loop._SATURATED, loop._DIVERGED) == (0.0, 1.0, 2.0)  # the seek loop's float rows
    assert packing.METRICS[packing.M_STATUS] == "status"


def test_seekspec_is_importable_where_it_was() -> None:
    from vsme.simulate import seeks, spec

    assert seeks.SeekSpec is spec.SeekSpec is vsme.SeekSpec is vsme.simulate.SeekSpec


# ------------------------------------------------------------------ checks
@pytest.mark.parametrize("bad, shown", [(4, "4"), (-1, "-1"), (2.5, "2.5"), (np.nan, "nan"), (7, "7")])
def test_check_status_rejects_a_non_member_naming_the_column(bad, shown) -> None:
    values = np.array([0, 1, bad, 3, bad], dtype=float if isinstance(bad, float) else np.int64)
    with pytest.raises(ConfigError) as exc:
        check_status(values, "column 'status'")
    msg = str(exc.value)
    assert exc.value.name == "column 'status'" and msg.startswith("column 'status': ")
    assert f"{shown} at row 2 is not a vsme.SeekStatus (0=ok,1=saturated,2=diverged,3=unsettled)" in msg, msg
    assert "2 value(s) out of 5" in msg


@pytest.mark.parametrize("values", [["ok"], np.array([True, False])])
def test_check_status_rejects_values_that_are_not_codes(values) -> None:
    with pytest.raises(ConfigError, match="not vsme.SeekStatus codes"):
        check_status(values, "status")


def test_check_status_accepts_members_as_ints_or_whole_floats_and_never_clips() -> None:
    got = check_status(np.array([[0.0, 1.0], [2.0, 3.0]]), "status")
    assert got.dtype == np.int8 and got.tolist() == [[0, 1], [2, 3]]
    assert check_status(np.array([3, 0], dtype=np.uint64), "status").tolist() == [3, 0]
    assert check_status(np.zeros(0, dtype=np.int8), "status").size == 0
    assert count_status(np.array([3, 3, 0, 2], dtype=np.int8), "status") == {
        "ok": 1, "saturated": 0, "diverged": 1, "unsettled": 2}
    with pytest.raises(ConfigError, match="4 at row 0"):
        count_status([4], "status")  # the clip it replaced would have counted it unsettled


def test_check_status_metadata() -> None:
    assert check_status_metadata(STATUS_FIELD_METADATA, "c") is True
    assert check_status_metadata({**STATUS_FIELD_METADATA, b"other": b"x"}, "c") is True
    assert check_status_metadata(None, "c") is False and check_status_metadata({b"other": b"x"}, "c") is False
    with pytest.raises(ConfigError, match="declares vsme.values='0=ok,1=bad', this vsme reads vsme.SeekStatus 0=ok"):
        check_status_metadata({**STATUS_FIELD_METADATA, b"vsme.values": b"0=ok,1=bad"}, "c")
    with pytest.raises(ConfigError, match="^c: declares vsme.enum='other'"):
        check_status_metadata({b"vsme.enum": b"other"}, "c")


def test_both_engines_report_members() -> None:
    spec = vsme.SeekSpec.uniform(8.0, 16, duration_s=7e-3)
    got = []
    for engine in ("lanes", "scalar"):
        s = vsme.simulate_seeks(spec, engine=engine).metrics["status"]
        assert s.dtype == np.int8
        got.append(check_status(s, "status").tolist())
    assert got[0] == got[1]


# ------------------------------------------------------------------ campaigns
@pytest.fixture(scope="module")
def campaign(tmp_path_factory) -> Path:
    return run(tmp_path_factory.mktemp("status") / "c", seeks=SEEKS, chunk_size=CHUNK)


def _cli(argv: list[str], capsys) -> tuple[int, list[str], str]:
    try:
        rc = main(argv)
    except SystemExit as exc:
        rc = int(exc.code)
    cap = capsys.readouterr()
    return rc, cap.err.strip().splitlines(), cap.out


def _rewrite_status_field(out: Path, index: int, metadata: dict[bytes, bytes] | None) -> Path:
    """Chunk ``index`` of ``out`` written again with the ``status`` field's metadata
    replaced (None: removed, as a chunk written before it carried any). The content and
    so its checksums do not change."""
    _, _, path = list(store.iter_chunk_files(out))[index]
    t = pq.read_table(path)
    i = t.schema.get_field_index("status")
    f = t.schema.field(i)
    f = f.remove_metadata() if metadata is None else f.with_metadata(metadata)
    t2 = pa.Table.from_arrays(t.columns, schema=t.schema.set(i, f))
    assert store.content_digest(t2) == store.chunk_digest(t.schema)
    pq.write_table(t2, path)
    return path


def test_a_fresh_chunk_declares_the_status_columns_meaning(campaign) -> None:
    for _, _, path in store.iter_chunk_files(campaign):
        schema = pq.read_schema(path)
        assert schema.field("status").metadata == {b"vsme.enum": b"vsme.SeekStatus",
                                                   b"vsme.values": b"0=ok,1=saturated,2=diverged,3=unsettled"}
        assert schema.field("status").type == pa.int8()
        assert all(not schema.field(n).metadata for n in schema.names if n != "status")
    summary = json.loads((campaign / "summary.json").read_text())
    assert list(summary["status"]) == ["ok", "saturated", "diverged", "unsettled"]
    assert sum(summary["status"].values()) == SEEKS


def test_a_chunk_written_before_the_metadata_is_read_as_before(campaign, tmp_path, capsys) -> None:
    import shutil

    out = Path(shutil.copytree(campaign, tmp_path / "old"))
    for k in range(SEEKS // CHUNK):
        path = _rewrite_status_field(out, k, None)
        assert pq.read_schema(path).field("status").metadata is None
    rc, err, text = _cli(["campaign", "--verify", str(out)], capsys)
    assert rc == 0 and "intact" in text, err
    assert read_table(out).equals(read_table(campaign))
    m = store.read_manifest(out)
    assert summarize(out, m) == summarize(campaign, m)


def test_a_chunk_declaring_another_meaning_is_refused(campaign, tmp_path, capsys) -> None:
    import shutil

    out = Path(shutil.copytree(campaign, tmp_path / "other"))
    path = _rewrite_status_field(out, 1, {**STATUS_FIELD_METADATA, b"vsme.values": b"0=ok,1=fine"})
    rc, err, _ = _cli(["campaign", "--verify", str(out)], capsys)
    assert rc == 2 and len(err) == 1 and path.name in err[0], err
    assert "column 'status': declares vsme.values='0=ok,1=fine'" in err[0], err[0]
    with pytest.raises(ConfigError, match="column 'status': declares"):
        read_table(out)


@pytest.fixture(scope="module")
def seven(campaign, tmp_path_factory) -> tuple[Path, Path]:
    """The campaign rewritten through the store API with seek 105's status 7: valid
    Parquet, every checksum (the chunk's, the manifest's) consistent with it."""

    def plant(cols: dict[str, np.ndarray]) -> None:
        cols["status"][105] = 7

    b = rewrite(campaign, tmp_path_factory.mktemp("seven") / "b", plant, chunk_size=CHUNK, estimator="vsme")
    return b, store.chunk_path(b, 100, 200)


def test_status_7_fails_verification_naming_the_file_and_the_column(seven) -> None:
    b, path = seven
    m = store.read_manifest(b)
    chk, table = store.read_chunk(path, 100, 200, m["fingerprint"], m["sha256"][path.name])
    assert not chk.ok and table is None
    assert chk.reason.startswith("invalid (column 'status': 7 at row 5 is not a vsme.SeekStatus"), chk.reason
    schema = store.arrow_schema(column_types(), m["fingerprint"])
    assert store.validate_chunk(path, 100, 200, schema, m["sha256"][path.name]).reason == chk.reason
    assert store.validate_chunk(store.chunk_path(b, 0, 100), 0, 100, schema).ok
    with pytest.raises(ConfigError) as exc:
        summarize(b, m)
    assert path.name in str(exc.value) and "column 'status'" in str(exc.value) and "7 at row 5" in str(exc.value)


def test_the_summary_counts_status_by_validation_not_clipping(campaign, monkeypatch) -> None:
    """The summary's own count refuses a code a reader let through (never clips it)."""
    from vsme.campaign import summary

    real = summary.iter_batches

    def tampered(camp, cols, *a, **k):
        for batch in real(camp, cols, *a, **k):
            batch["status"] = batch["status"].copy()
            batch["status"][0] = 7
            yield batch

    monkeypatch.setattr(summary, "iter_batches", tampered)
    with pytest.raises(ConfigError, match=r"column 'status' of .*: 7 at row 0 is not a vsme.SeekStatus"):
        summary.summarize(campaign, store.read_manifest(campaign))


def test_cli_refuses_status_7_with_exit_2_and_one_line(campaign, seven, tmp_path, capsys) -> None:
    b, path = seven
    rc, err, out = _cli(["compare", str(campaign), str(b), "--out", str(tmp_path / "cmp")], capsys)
    assert rc == 2 and out == "" and len(err) == 1, err
    assert err[0].startswith("vsme compare: error: DIR_B: ") and path.name in err[0], err[0]
    assert "column 'status': 7 at row 5 is not a vsme.SeekStatus" in err[0] and not (tmp_path / "cmp").exists()
    rc, err, _ = _cli(["campaign", "--verify", str(b)], capsys)
    assert rc == 2 and len(err) == 1 and path.name in err[0] and "column 'status'" in err[0], err


def test_simulate_seeks_refuses_a_status_the_engine_should_never_write(monkeypatch) -> None:
    """The engine's float row of codes is checked, not cast: a code that is no member
    (an engine bug) is a SimulationError naming the engine, never a silent int8."""
    from vsme.simulate import lanes
    from vsme.simulate.packing import M_STATUS, METRICS
    from vsme.simulate.seeks import simulate_seeks
    from vsme.simulate.system import SeekSystem

    real = lanes.run_lanes

    def broken(*args):
        real(*args)
        metrics = next(a for a in args if isinstance(a, np.ndarray) and a.ndim == 2 and a.shape[1] == len(METRICS))
        metrics[:, M_STATUS] = 7.0

    monkeypatch.setattr(lanes, "run_lanes", broken)
    spec = vsme.SeekSpec.uniform(8.0, 64, duration_s=0.01)
    with pytest.raises(vsme.SimulationError, match="lanes engine wrote a status"):
        simulate_seeks(spec, SeekSystem.from_config(), engine="lanes")
    monkeypatch.setattr(lanes, "run_lanes", real)
    assert simulate_seeks(spec, SeekSystem.from_config(), engine="lanes").metrics["status"].dtype == np.int8
