"""Evaluation utilities: per-episode metrics, aggregation over evaluation episodes and
checkpoint selection, as defined in the paper's "Experiment Results" section."""
