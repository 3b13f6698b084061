"""Faults on disk and around a campaign: corrupt chunks, tampered manifests, a second
owner, a full disk, an unreachable or lost scheduler.

Each fault must end in one of two ways: the campaign notices it and recovers (a
resume recomputes what is damaged and the table equals an undamaged run), or the
command refuses it with exit 2 and one line, changing nothing on disk.
"""

from __future__ import annotations

import errno
import hashlib
import json
import os
import random
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from vsme import ConfigError
from vsme.campaign import store
from vsme.campaign.runner import read_table, run_campaign
from vsme.campaign.verify import verify_campaign
from vsme.cli.main import main
from vsme.config.loader import parse_config

FAST = {"population": {"distance_max_tracks": 2000.0, "gain_factor": [0.8, 1.2], "temperature": "mixed"},
        "seek": {"post_seek_s": 3e-3, "off_track_timeout_s": 2e-3, "off_track_window_tracks": 0.15}}
SEEKS, SEED, CHUNK = 300, 5, 100
TOML = ('[population]\ndistance_max_tracks = 2000.0\ngain_factor = [0.8, 1.2]\ntemperature = "mixed"\n'
        "[seek]\npost_seek_s = 3e-3\noff_track_timeout_s = 2e-3\noff_track_window_tracks = 0.15\n")


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("ref") / "c"
    res = run_campaign(parse_config(FAST), seeks=SEEKS, seed=SEED, out=out, workers=1, chunk_size=CHUNK)
    return out, res, read_table(out)


@pytest.fixture()
def conf(tmp_path):
    p = tmp_path / "fast.toml"
    p.write_text(TOML)
    return p


def _copy(src: Path, dst: Path) -> Path:
    import shutil

    shutil.copytree(src, dst)
    return dst


def _cli(argv: list[str], capsys) -> tuple[int, list[str], str]:
    try:
        rc = main(argv)
    except SystemExit as exc:
        rc = int(exc.code)
    cap = capsys.readouterr()
    return rc, cap.err.strip().splitlines(), cap.out


def _resume(conf: Path, out: Path) -> list[str]:
    return ["campaign", str(conf), "--seeks", str(SEEKS), "--seed", str(SEED), "--out", str(out), "--workers", "1",
            "--resume", "--quiet"]


def _snapshot(out: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted((out / store.CHUNK_DIR).iterdir())}


# ------------------------------------------------------------------ checksums
def test_no_single_bit_flip_passes_with_changed_data(reference, tmp_path, fuzz_report):
    """Flip one bit anywhere in a chunk file: it is rejected, or what it reads is the original data."""
    src, _, _ = reference
    manifest = json.loads((src / store.MANIFEST).read_text())
    a, b, path = next(store.iter_chunk_files(src))
    schema = pq.read_schema(path)
    raw = bytearray(path.read_bytes())
    original = pq.read_table(path)
    rng = random.Random(7)
    flipped = tmp_path / path.name
    outcome = {"rejected": 0, "unchanged data": 0}
    for _ in range(1000):
        bit = rng.randrange(8 * len(raw))
        data = bytearray(raw)
        data[bit // 8] ^= 1 << (bit % 8)
        flipped.write_bytes(bytes(data))
        chk = store.validate_chunk(flipped, a, b, schema, expected=manifest["sha256"][path.name])
        if chk.ok:
            assert pq.read_table(flipped).equals(original), f"bit {bit} changed the data and passed"
            outcome["unchanged data"] += 1
        else:
            outcome["rejected"] += 1
    fuzz_report.append(f"chunk bit flips: 1000 single-bit flips of a {len(raw)}-byte chunk: {outcome['rejected']} "
                       f"rejected, {outcome['unchanged data']} passed with the data unchanged, 0 passed changed")
    assert outcome["rejected"] > 500


def test_overwritten_bytes_are_found_by_verify_and_recomputed_by_resume(reference, conf, tmp_path, capsys):
    src, ref_res, ref = reference
    out = _copy(src, tmp_path / "c")
    files = [p for _, _, p in store.iter_chunk_files(out)]
    raw = bytearray(files[1].read_bytes())
    # 16 bytes inside the values of the largest column chunk (its byte range from the
    # footer): the middle of the file may be the redundant column metadata some pyarrow
    # versions write between chunks, which no reader uses and no checksum of data covers
    rg = pq.ParquetFile(files[1]).metadata.row_group(0)
    col = max((rg.column(i) for i in range(rg.num_columns)), key=lambda c: c.total_compressed_size)
    end = (col.dictionary_page_offset if col.has_dictionary_page else col.data_page_offset) + col.total_compressed_size
    mid = (col.data_page_offset + end) // 2
    raw[mid:mid + 16] = bytes(16)
    files[1].write_bytes(bytes(raw))
    rc, err, _ = _cli(["campaign", "--verify", str(out)], capsys)
    assert rc == 2 and len(err) == 1 and files[1].name in err[0] and "1 of 3 chunks fail verification" in err[0], err
    rc, err, text = _cli(_resume(conf, out), capsys)
    assert rc == 0
    assert any("1 of 3 chunk(s) on disk failed verification" in e for e in err), err
    assert "1 chunks computed, 2 reused and verified, 1 failing verification recomputed" in text
    assert read_table(out).equals(ref)
    rc, _, text = _cli(["campaign", "--verify", str(out)], capsys)
    assert rc == 0 and "intact" in text


@pytest.mark.parametrize("checksum", ["kept", "recomputed"])
def test_a_rewritten_valid_chunk_with_flipped_values_is_rejected(reference, conf, tmp_path, capsys, checksum):
    """A chunk rewritten as valid Parquet with 50 off_track values flipped: with its old
    checksum the content does not match it; with a recomputed checksum the manifest's
    does not match. Either way the resume recomputes it and the summary is the original."""
    src, ref_res, ref = reference
    out = _copy(src, tmp_path / "c")
    _, _, path = list(store.iter_chunk_files(out))[2]
    t = pq.read_table(path)
    off = t.column("off_track").to_numpy().copy()
    off[:50] = ~off[:50]
    t2 = t.set_column(t.schema.get_field_index("off_track"), t.schema.field("off_track"), pa.array(off))
    meta = dict(t.schema.metadata)
    if checksum == "recomputed":
        meta[b"vsme.sha256"] = store.content_digest(t2).encode()
    pq.write_table(t2.replace_schema_metadata(meta), path)
    reason = store.validate_chunk(path, 200, 300, t.schema,
                                  expected=json.loads((out / store.MANIFEST).read_text())["sha256"][path.name]).reason
    assert reason.startswith("corrupt" if checksum == "kept" else "changed"), reason
    rc, err, _ = _cli(["campaign", "--verify", str(out)], capsys)
    assert rc == 2 and len(err) == 1 and path.name in err[0]
    rc, _, _ = _cli(_resume(conf, out), capsys)
    assert rc == 0 and read_table(out).equals(ref)
    assert json.loads((out / "summary.json").read_text())["off_track"] == ref_res.summary["off_track"]


def test_verify_finds_a_changed_summary(reference, tmp_path, capsys):
    out = _copy(reference[0], tmp_path / "c")
    s = json.loads((out / "summary.json").read_text())
    s["off_track"]["failures"] += 1
    (out / "summary.json").write_text(json.dumps(s))
    rc, err, _ = _cli(["campaign", "--verify", str(out)], capsys)
    assert rc == 2 and len(err) == 1 and "summary.json: differs" in err[0]
    rc, err, _ = _cli(["campaign", "--verify", str(out), "--seeks", "10"], capsys)
    assert rc == 2 and len(err) == 1 and "cannot be combined with --seeks" in err[0]


# ------------------------------------------------------------------ manifests
def _edit(m: dict, how: str) -> dict | str:
    if how == "no fingerprint":
        del m["fingerprint"]
    elif how.startswith("chunk_size "):
        m["chunk_size"] = json.loads(how.split(" ", 1)[1])
    elif how.startswith("seeks "):
        m["seeks"] = json.loads(how.split(" ", 1)[1])
    elif how == "seed edited":
        m["identity"]["seed"] = 6
    elif how == "config edited":
        m["identity"]["config"]["vsm"]["gamma"] = 0.5
    elif how == "chunk off the grid":
        m["chunks"].append("chunk-000000000007-000000000009.parquet")
    elif how == "checksum missing":
        del m["sha256"][m["chunks"][0]]
    elif how == "sessions garbage":
        m["sessions"] = [{"wall_s": "abc"}]
    elif how == "format 1":
        m["format"] = 1
    elif how == "not json":
        return "{not json"
    return m


@pytest.mark.parametrize("how", ["no fingerprint", 'chunk_size 0', 'chunk_size "abc"', "chunk_size -100",
                                 'seeks "many"', "seeks -5", "seed edited", "config edited", "chunk off the grid",
                                 "checksum missing", "sessions garbage", "format 1", "not json"])
def test_a_tampered_manifest_is_one_line_and_deletes_nothing(reference, conf, tmp_path, capsys, how):
    out = _copy(reference[0], tmp_path / "c")
    m = _edit(json.loads((out / store.MANIFEST).read_text()), how)
    (out / store.MANIFEST).write_text(m if isinstance(m, str) else json.dumps(m))
    before = _snapshot(out)
    for argv in (_resume(conf, out), ["campaign", "--verify", str(out)]):
        rc, err, _ = _cli(argv, capsys)
        assert rc == 2 and len(err) == 1, (how, err)
        assert ("--out" in err[0] or "--verify" in err[0]) and "manifest" in err[0], err[0]
    assert _snapshot(out) == before


def test_chunks_without_a_manifest_are_never_deleted(reference, conf, tmp_path, capsys):
    """The issue's case: manifest and summaries deleted, a resume without --chunk-size."""
    out = _copy(reference[0], tmp_path / "c")
    for name in (store.MANIFEST, "summary.json", "summary.html"):
        (out / name).unlink()
    before = _snapshot(out)
    rc, err, _ = _cli(_resume(conf, out), capsys)
    assert (
        rc == 2
        and len(err) == 1
        and "3 chunk file(s) but no manifest.json" in err[0]
        and "nothing was deleted" in err[0]
    )
    assert _snapshot(out) == before


# ------------------------------------------------------------------ one owner
_HOLD = ("import sys, time\nfrom pathlib import Path\nfrom vsme.campaign.lock import CampaignLock\n"
         "lock = CampaignLock(Path(sys.argv[1])).acquire()\nprint('locked', flush=True)\ntime.sleep(120)\n")


def test_a_second_process_is_refused_and_a_stale_lock_taken_over(reference, conf, tmp_path, capsys):
    out = _copy(reference[0], tmp_path / "c")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    holder = subprocess.Popen([sys.executable, "-c", _HOLD, str(out)], stdout=subprocess.PIPE, text=True, env=env)
    try:
        assert holder.stdout.readline().strip() == "locked"
        before = _snapshot(out)
        for argv in (_resume(conf, out), ["campaign", "--verify", str(out)]):
            rc, err, _ = _cli(argv, capsys)
            assert rc == 2 and len(err) == 1 and f"pid {holder.pid} on host" in err[0] and "in use" in err[0], err
        assert _snapshot(out) == before
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait()
    # the holder died without releasing: its lock file still names it, its flock is gone
    assert f'"pid": {holder.pid}' in (out / "campaign.lock").read_text()
    rc, err, _ = _cli(_resume(conf, out), capsys)
    assert rc == 0 and any(f"took over the stale lock of pid {holder.pid}" in e for e in err), err
    assert (out / "campaign.lock").read_text() == ""  # released cleanly


def test_a_campaign_started_in_a_locked_new_directory_leaves_it_alone(conf, tmp_path, capsys):
    out = tmp_path / "fresh"
    out.mkdir()
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    holder = subprocess.Popen([sys.executable, "-c", _HOLD, str(out)], stdout=subprocess.PIPE, text=True, env=env)
    try:
        assert holder.stdout.readline().strip() == "locked"
        argv = ["campaign", str(conf), "--seeks", "20", "--seed", "8", "--out", str(out), "--workers", "1", "--quiet"]
        rc, err, _ = _cli(argv, capsys)
        assert rc == 2 and len(err) == 1 and "in use by another vsme campaign" in err[0]
        assert sorted(p.name for p in out.iterdir()) == ["campaign.lock"]
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait()


# ------------------------------------------------------------------ a full disk
def test_a_full_disk_mid_campaign_is_one_line_and_resumable(reference, conf, tmp_path, capsys, monkeypatch):
    _, _, ref = reference
    out = tmp_path / "c"
    real = pq.write_table
    calls = {"n": 0}

    def full_after_two(*args, **kw):
        calls["n"] += 1
        if calls["n"] > 2:
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(*args, **kw)

    monkeypatch.setattr(pq, "write_table", full_after_two)
    argv = ["campaign", str(conf), "--seeks", str(SEEKS), "--seed", str(SEED), "--out", str(out), "--workers", "1",
            "--chunk-size", str(CHUNK), "--quiet"]
    rc, err, _ = _cli(argv, capsys)
    assert rc == 2 and len(err) == 1, err
    assert "--out: cannot write" in err[0] and "chunk-000000000200-000000000300.parquet" in err[0]
    assert "No space left on device" in err[0] and "nothing was left half-written" in err[0]
    assert not [p for p in out.rglob(".*") if p.name != "campaign.lock"]  # no temporary left
    m = json.loads((out / store.MANIFEST).read_text())
    assert m["chunks"] == [p.name for _, _, p in store.iter_chunk_files(out)] and len(m["chunks"]) == 2
    monkeypatch.undo()
    rc, _, text = _cli(_resume(conf, out), capsys)
    assert rc == 0 and "1 chunks computed, 2 reused and verified" in text
    assert read_table(out).equals(ref)


def test_a_full_disk_while_plotting_leaves_no_file(tmp_path, capsys, monkeypatch):
    from matplotlib.figure import Figure

    def full(self, fh, **kw):  # noqa: ARG001  (Figure.savefig's signature)
        fh.write(b"\x89PNG partial")
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(Figure, "savefig", full)
    png = tmp_path / "seek.png"
    rc, err, _ = _cli(["seek", "--distance", "8", "--plot", str(png)], capsys)
    assert rc == 2 and len(err) == 1 and err[0].startswith("vsme seek: error: --plot: cannot write")
    assert list(tmp_path.iterdir()) == []
    # vsme design draws before it prints: the one line is the error, naming --plot (it has no --out)
    rc, err, out = _cli(["design", "--plot", str(png)], capsys)
    assert rc == 2 and out == "" and len(err) == 1 and err[0].startswith("vsme design: error: --plot: cannot write")
    assert list(tmp_path.iterdir()) == []


# ------------------------------------------------------------------ the scheduler
def _closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.parametrize("address", ["garbage", "tcp://", "tcp://127.0.0.1:99999", "http://127.0.0.1:8786", "closed"])
def test_a_bad_scheduler_fails_fast_with_one_line(conf, tmp_path, capsys, address):
    if address == "closed":
        address = f"tcp://127.0.0.1:{_closed_port()}"
    out = tmp_path / "c"
    t0 = time.monotonic()
    rc, err, _ = _cli(["campaign", str(conf), "--seeks", "20", "--out", str(out), "--scheduler", address,
                       "--scheduler-timeout", "1", "--quiet"], capsys)
    took = time.monotonic() - t0
    assert rc == 2 and len(err) == 1 and "--scheduler" in err[0], err
    assert took < 8.0, took  # the timeout (1 s) and the start-up, not distributed's own retries
    assert not out.exists()  # nothing left behind


def test_a_lost_scheduler_stops_with_one_error_and_leaves_a_resumable_campaign(reference, tmp_path):
    distributed = pytest.importorskip("distributed")  # noqa: F841
    code = ("import distributed, time\n"
            "c = distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, protocol='tcp://',"
            " host='127.0.0.1', dashboard_address=None)\nprint(c.scheduler_address, flush=True)\ntime.sleep(120)\n")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                            text=True, env=env)
    try:
        address = proc.stdout.readline().strip()
        if not address.startswith("tcp://"):
            pytest.skip("a local Dask scheduler could not start here")
        seen = []

        def kill_after_one(a, b):  # noqa: ARG001  (the patched function's signature)
            seen.append(a)
            if len(seen) == 1:
                proc.send_signal(signal.SIGKILL)

        from vsme._errors import SimulationError

        out = tmp_path / "c"
        with pytest.raises(SimulationError, match="lost the Dask cluster .* rerun with --resume"):
            run_campaign(parse_config(FAST), seeks=SEEKS, seed=SEED, out=out, scheduler=address, chunk_size=CHUNK // 4,
                         scheduler_timeout=1.0, on_chunk=kill_after_one)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    m = json.loads((out / store.MANIFEST).read_text())
    assert m["sessions"][-1]["interrupted"] and m["chunks"]
    res = run_campaign(parse_config(FAST), seeks=SEEKS, seed=SEED, out=out, workers=1, resume=True)
    assert res.chunks_reused == len(m["chunks"]) >= 1
    assert read_table(out).equals(reference[2])
    assert verify_campaign(out).ok


def test_kill_9_leaves_a_campaign_that_verifies_after_resume(reference, conf, tmp_path, capsys):
    """Chunks written just before a kill are not yet in the manifest: the resume
    verifies them by the checksum they carry and reuses them."""
    src, _, ref = reference
    out = _copy(src, tmp_path / "c")
    m = json.loads((out / store.MANIFEST).read_text())
    m["chunks"], m["sha256"] = m["chunks"][:1], {m["chunks"][0]: m["sha256"][m["chunks"][0]]}
    (out / store.MANIFEST).write_text(json.dumps(m))
    (out / "summary.json").unlink()
    rc, err, _ = _cli(["campaign", "--verify", str(out)], capsys)
    assert rc == 2 and "not recorded in the manifest" in err[0]
    rc, _, text = _cli(_resume(conf, out), capsys)
    assert rc == 0 and "0 chunks computed, 3 reused and verified" in text
    assert read_table(out).equals(ref) and np.all(read_table(out).column("seek_id").to_numpy() == np.arange(SEEKS))


# ------------------------------------------------------------------ every reader verifies
def _rewrite_chunk(out: Path, index: int, checksum: str) -> Path:
    """Rewrite chunk ``index`` as valid Parquet with every ``off_track`` True, its old
    checksum kept in its metadata or recomputed for the new content."""
    _, _, path = list(store.iter_chunk_files(out))[index]
    t = pq.read_table(path)
    t2 = t.set_column(t.schema.get_field_index("off_track"), t.schema.field("off_track"),
                      pa.array(np.ones(t.num_rows, dtype=bool)))
    meta = dict(t.schema.metadata)
    if checksum == "recomputed":
        meta[b"vsme.sha256"] = store.content_digest(t2).encode()
    pq.write_table(t2.replace_schema_metadata(meta), path)
    return path


@pytest.mark.parametrize("checksum", ["kept", "recomputed"])
def test_compare_summary_and_the_readers_refuse_a_chunk_that_fails_its_checksum(reference, tmp_path, capsys,
                                                                                checksum):
    """The chunk of B rewritten with every seek failing: compare must not count it (it
    reported 356 failures where there were 177, p = 1e-107, before the readers verified)."""
    from vsme.campaign.reader import iter_batches, open_campaign
    from vsme.campaign.summary import summarize

    a = _copy(reference[0], tmp_path / "a")
    b = _copy(reference[0], tmp_path / "b")
    path = _rewrite_chunk(b, 1, checksum)
    rc, err, out = _cli(["compare", str(a), str(b), "--out", str(tmp_path / "cmp")], capsys)
    assert rc == 2 and out == "" and len(err) == 1, err
    assert err[0].startswith("vsme compare: error: DIR_B: ") and path.name in err[0], err[0]
    assert ("corrupt" if checksum == "kept" else "changed") in err[0] and not (tmp_path / "cmp").exists()
    rc, err, _ = _cli(["compare", str(b), str(a), "--out", str(tmp_path / "cmp")], capsys)
    assert rc == 2 and err[0].startswith("vsme compare: error: DIR_A: ")
    with pytest.raises(ConfigError) as exc:
        list(iter_batches(open_campaign(b, "DIR"), ["off_track"]))
    assert path.name in str(exc.value)
    with pytest.raises(ConfigError):
        read_table(b)
    with pytest.raises(ConfigError):
        summarize(b, json.loads((b / store.MANIFEST).read_text()))
    # the undamaged pair compares, and says the two are the same seeks with no difference
    rc, err, out = _cli(["compare", str(a), str(_copy(reference[0], tmp_path / "a2")), "--json"], capsys)
    assert rc == 0 and json.loads(out)["overall"]["verdict"] == "no_difference"


def test_a_reader_refuses_a_campaign_whose_manifest_lacks_a_chunk(reference, tmp_path, capsys):
    out = _copy(reference[0], tmp_path / "c")
    m = json.loads((out / store.MANIFEST).read_text())
    m["chunks"] = m["chunks"][:-1]
    (out / store.MANIFEST).write_text(json.dumps(m))
    rc, err, _ = _cli(["compare", str(out), str(_copy(reference[0], tmp_path / "d"))], capsys)
    assert rc == 2 and "DIR_A" in err[0] and "did not finish" in err[0], err


def _figure_debris(out: Path) -> tuple[Path, Path, Path]:
    """What a kill during the summary figures leaves, and two look-alikes that are not vsme's."""
    ours = out / ".figures-k9x2_ab7"
    ours.mkdir()
    (ours / "summary_settle_cdf.png").write_bytes(b"\x89PNG half")
    (ours / ".summary_failures.png.q1w2e3r4.tmp").write_bytes(b"\x89PNG")
    theirs = out / ".figures-mydrafts"
    theirs.mkdir()
    (theirs / "notes.txt").write_text("mine")
    tmp_like = out / ".notes.tmp"
    tmp_like.write_text("mine too")
    return ours, theirs, tmp_like


def test_temporaries_of_a_kill_are_named_by_verify_and_removed_by_resume_and_nothing_else(reference, conf, tmp_path,
                                                                                        capsys):
    out = _copy(reference[0], tmp_path / "c")
    ours, theirs, tmp_like = _figure_debris(out)
    (out / "README.txt").write_text("a colleague's notes")
    (out / store.CHUNK_DIR / "extra.parquet").write_bytes(b"x")
    before = {p: p.stat().st_mtime_ns for p in out.rglob("*")}
    rc, _, text = _cli(["campaign", "--verify", str(out)], capsys)
    assert rc == 0 and "intact" in text, text
    assert ".figures-k9x2_ab7/" in text and "which vsme campaign --resume removes" in text, text
    assert "vsme did not write" in text and ".figures-mydrafts/" in text and "README.txt" in text, text
    assert {p: p.stat().st_mtime_ns for p in out.rglob("*")} == before  # verify is read only
    rc, err, _ = _cli(_resume(conf, out), capsys)
    assert rc == 0
    assert any("removed 1 temporary" in e and ".figures-k9x2_ab7" in e for e in err), err
    assert any("left alone" in e and "README.txt" in e and "chunks/extra.parquet" in e for e in err), err
    assert not ours.exists()
    assert (theirs / "notes.txt").read_text() == "mine" and tmp_like.read_text() == "mine too"
    assert (out / "README.txt").exists() and (out / store.CHUNK_DIR / "extra.parquet").exists()
    rc, _, text = _cli(["campaign", "--verify", str(out)], capsys)
    assert rc == 0 and "temporary" not in text and "README.txt" in text


# ------------------------------------------------------------------ look-alikes are never vsme's
def _grow(conf: Path, out: Path, seeks: int) -> list[str]:
    return ["campaign", str(conf), "--seeks", str(seeks), "--seed", str(SEED), "--out", str(out), "--workers", "1",
            "--resume", "--quiet"]


@pytest.mark.parametrize("what", ["notes", "another campaign's chunk", "directory"])
def test_a_growing_campaign_removes_its_superseded_chunk_only_when_proven_its_own(conf, tmp_path, capsys, what):
    # a campaign of 250 seeks in chunks of 100 ends with the chunk 200-250; grown to 300 seeks, its chunk
    # 200-300 supersedes that one, which is removed only when it verifies against the manifest
    out = tmp_path / "c"
    base = ["campaign", str(conf), "--seeks", "250", "--seed", str(SEED), "--out", str(out), "--workers", "1",
            "--chunk-size", str(CHUNK), "--quiet"]
    assert _cli(base, capsys)[0] == 0
    old = out / store.CHUNK_DIR / "chunk-000000000200-000000000250.parquet"
    proven = _copy(out, tmp_path / "proven")
    rc, err, _ = _cli(_grow(conf, proven, 300), capsys)
    assert rc == 0 and any("removed chunk-000000000200-000000000250.parquet: the campaign grew from 250 to 300" in e
                           for e in err), err
    assert not (proven / old.relative_to(out)).exists()
    if what == "notes":
        old.write_text("my precious notes")
    elif what == "directory":
        old.unlink()
        old.mkdir()
        (old / "keep.txt").write_text("mine")
    else:  # the same range of another campaign (another seed): valid Parquet, not this campaign's chunk
        other = tmp_path / "other"
        assert _cli(["campaign", str(conf), "--seeks", "250", "--seed", "99", "--out", str(other), "--workers", "1",
                     "--chunk-size", str(CHUNK), "--quiet"], capsys)[0] == 0
        old.write_bytes((other / old.relative_to(out)).read_bytes())
    before = old.read_text() if what == "notes" else None
    rc, err, _ = _cli(_grow(conf, out, 300), capsys)
    assert rc == 0, err
    assert any("left chunk-000000000200-000000000250.parquet alone" in e and "not proven the campaign's own" in e
               for e in err), err
    assert old.exists()
    if what == "notes":
        assert old.read_text() == before
    if what == "directory":
        assert (old / "keep.txt").read_text() == "mine"
    assert read_table(out).equals(read_table(proven))  # the grown campaign is complete and the same


def test_a_lock_file_vsme_did_not_write_is_refused_and_left_as_it_is(reference, conf, tmp_path, capsys):
    precious = tmp_path / "precious.txt"
    precious.write_text("data outside the campaign")
    linked = _copy(reference[0], tmp_path / "linked")
    (linked / "campaign.lock").unlink()
    (linked / "campaign.lock").symlink_to(precious)
    rc, err, _ = _cli(_resume(conf, linked), capsys)
    assert rc == 2 and len(err) == 1 and "--out" in err[0] and "symbolic link" in err[0], err
    assert precious.read_text() == "data outside the campaign"
    fresh = tmp_path / "fresh"
    fresh.mkdir()
    (fresh / "campaign.lock").write_text("my notes")
    argv = ["campaign", str(conf), "--seeks", "20", "--seed", "8", "--out", str(fresh), "--workers", "1", "--quiet"]
    rc, err, _ = _cli(argv, capsys)
    assert rc == 2 and len(err) == 1 and "--out" in err[0] and "not a lock vsme wrote" in err[0], err
    assert sorted(p.name for p in fresh.iterdir()) == ["campaign.lock"]
    assert (fresh / "campaign.lock").read_text() == "my notes"


def test_names_that_only_look_like_temporaries_are_not_vsmes(reference, conf, tmp_path, capsys):
    fresh = tmp_path / "fresh"
    fresh.mkdir()
    (fresh / ".thesis.draft001.tmp").write_text("user data")
    argv = ["campaign", str(conf), "--seeks", "20", "--seed", "8", "--out", str(fresh), "--workers", "1", "--quiet"]
    rc, err, _ = _cli(argv, capsys)
    assert rc == 2 and len(err) == 1 and "is not empty and holds no campaign" in err[0], err
    assert (fresh / ".thesis.draft001.tmp").read_text() == "user data"
    out = _copy(reference[0], tmp_path / "c")
    theirs = {out / ".mydata.12345678.tmp": "a", out / store.CHUNK_DIR / ".results.abcdefgh.tmp": "b",
              out / ".write-test-zzzzzzzz": "c", out / ".figures-photos01" / "summary_holiday.png": "d"}
    (out / ".figures-photos01").mkdir()
    for p, text in theirs.items():
        p.write_text(text)
    ours = [out / ".manifest.json.a1b2c3d4.tmp", out / store.CHUNK_DIR / ".chunk-000000000000-000000000100.parquet"
            ".zz99xx00.tmp", out / ".write-test-q1w2e3r4"]
    for p in ours:
        p.write_bytes(b"" if "write-test" in p.name else b"half")
    rc, err, _ = _cli(_resume(conf, out), capsys)
    assert rc == 0 and any("removed 3 temporary" in e for e in err), err
    assert not any(p.exists() for p in ours)
    assert all(p.read_text() == text for p, text in theirs.items())


def test_compare_never_replaces_or_removes_a_figure_it_did_not_draw(reference, tmp_path, capsys):
    from vsme.report._style import drawn_by_vsme

    a, b = reference[0], _copy(reference[0], tmp_path / "b")
    out = tmp_path / "cmp"
    out.mkdir()
    (out / "compare_offtrack_distance.png").write_text("my own figure")
    (out / "other.txt").write_text("keep")
    rc, err, _ = _cli(["compare", str(a), str(b), "--by", "gain", "--out", str(out)], capsys)
    assert rc == 2 and len(err) == 1 and "--out" in err[0] and "is not a figure vsme drew" in err[0], err
    assert sorted(p.name for p in out.iterdir()) == ["compare_offtrack_distance.png", "other.txt"]
    assert (out / "compare_offtrack_distance.png").read_text() == "my own figure"
    (out / "compare_offtrack_distance.png").unlink()
    assert _cli(["compare", str(a), str(b), "--out", str(out)], capsys)[0] == 0
    drawn = json.loads((out / "compare.json").read_text())["figures"]
    assert drawn and all(drawn_by_vsme(out / f["file"]) for f in drawn)
    # its own figures it replaces, and removes one the next page does not draw
    names = {f["file"] for f in drawn}
    assert _cli(["compare", str(a), str(b), "--by", "gain", "--out", str(out)], capsys)[0] == 0
    again = {f["file"] for f in json.loads((out / "compare.json").read_text())["figures"]}
    assert {p.name for p in out.glob("*.png")} == again and (out / "other.txt").read_text() == "keep"
    assert names  # (the first page drew at least one figure)


def test_an_oversized_manifest_is_named_once_by_the_option_that_read_it(reference, tmp_path, capsys):
    out = _copy(reference[0], tmp_path / "c")
    with open(out / store.MANIFEST, "r+b") as fh:
        fh.truncate(store.MAX_MANIFEST_BYTES + 1)  # sparse: no disk used
    for argv, name in ((["campaign", "--verify", str(out)], "--verify"), (["compare", str(out), str(out)], "DIR_A")):
        rc, err, _ = _cli(argv, capsys)
        assert rc == 2 and len(err) == 1 and name in err[0] and "is larger than" in err[0], err
        assert "--out" not in err[0] and "not a readable campaign manifest" not in err[0], err
