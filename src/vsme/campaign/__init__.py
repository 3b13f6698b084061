"""Monte-Carlo campaigns and automatic tuning.

:mod:`.runner` (:func:`run_campaign`: chunked, resumable, Parquet), :mod:`.store`
(the on-disk layout, atomic writes, chunk validation), :mod:`.backend` (this
process on one or more threads, or a Dask cluster), :mod:`.worker` (one chunk, a pure
function of its task), :mod:`.reader` (a finished campaign streamed in batches, two
paired by seek id), :mod:`.summary` (streaming summary, figures), :mod:`.compare`
(paired comparison of two campaigns) with the statistics of :mod:`.paired`,
:mod:`.pages` (the HTML pages) and :mod:`.tune` (successive halving with common
random numbers). Importing it loads numba and pyarrow.

API: :func:`~vsme.campaign.runner.run_campaign`, :func:`~vsme.campaign.runner.read_table`,
:func:`~vsme.campaign.compare.compare_campaigns`, :func:`~vsme.campaign.tune.tune`.
"""

__all__: list[str] = []
