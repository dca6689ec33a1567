"""Campaigns: Monte Carlo dispersions and parameter sweeps of headless runs on Dask (docs/campaigns.md).

``spec`` (the campaign file and the parameters of run i), ``runner`` (one run in a worker),
``engine`` (Dask cluster, journal, results tables, resume), ``report`` (campaign.html)."""
