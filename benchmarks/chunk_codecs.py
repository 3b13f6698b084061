"""What a campaign chunk costs to write with each Parquet codec, side by side.

A chunk of the bench's campaign (10,000 seeks of the bench's seek, its columns as
:func:`vsme.campaign.worker.CampaignSystem.simulate` returns them) is written to memory
with each codec in turn (no dictionary pages, as :func:`vsme.campaign.store.write_chunk`
writes), the codecs alternating over ``--rounds`` rounds; the best CPU time of each is
printed with the file's size. The content digest, which every codec shares, is timed
beside them. :data:`vsme.campaign.store.CHUNK_COMPRESSION` is the codec chunks are
written with::

    python benchmarks/chunk_codecs.py [--rounds 20] [--seeks 10000]
"""

from __future__ import annotations

import argparse
import io
import time

import numba
import pyarrow as pa
import pyarrow.parquet as pq

from vsme.campaign import store
from vsme.campaign.bench import bench_config
from vsme.campaign.worker import CampaignSystem, column_types

CODECS = ("zstd", "lz4", "snappy", "none")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=20)
    ap.add_argument("--seeks", type=int, default=10_000)
    args = ap.parse_args()
    numba.set_num_threads(1)
    ctx = CampaignSystem.build(bench_config())
    cols = ctx.simulate(1, 0, args.seeks)
    schema = store.arrow_schema(column_types(), "benchmark")
    table = pa.Table.from_arrays([pa.array(cols[f.name], type=f.type) for f in schema], schema=schema)
    best = {c: float("inf") for c in (*CODECS, "digest")}
    size = {}
    for _ in range(args.rounds):
        for codec in CODECS:
            buf = io.BytesIO()
            t0 = time.process_time()
            pq.write_table(table, buf, compression=codec, use_dictionary=False)
            best[codec] = min(best[codec], time.process_time() - t0)
            size[codec] = len(buf.getvalue())
        t0 = time.process_time()
        store.content_digest(table)
        best["digest"] = min(best["digest"], time.process_time() - t0)
    print(f"chunk of {args.seeks} seeks, best of {args.rounds} rounds (CPU ms; chunks use "
          f"{store.CHUNK_COMPRESSION!r})")
    for codec in CODECS:
        mb = size[codec] / 1e6 * 1000 / args.seeks
        print(f"  {codec:7s} {1e3 * best[codec]:6.2f} ms  {mb:.3f} MB per 1000 seeks")
    print(f"  digest  {1e3 * best['digest']:6.2f} ms  (SHA-256 of the content, every codec)")


if __name__ == "__main__":
    main()
