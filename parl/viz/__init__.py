"""Plotting helpers (matplotlib, Agg; no display needed). CLI: ``python -m parl.viz``."""
