"""Dimensioning jobs (docs/model.md §5): request schema, the pure per-task computation, the Dask
engine and the nightly recalculation."""
