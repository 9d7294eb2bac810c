"""Comparing demonstrations: the paper's metrics and the smoothing baselines."""
