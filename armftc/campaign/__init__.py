"""Robustness campaigns: a grid of factors times Monte Carlo draws of an uncertain vehicle,
run on all cores (or a Ray cluster), one Parquet row per run (work in progress, issue 9)."""
