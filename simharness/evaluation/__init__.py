"""Evaluation: scoring a graph against the ground truth, trajectory errors, the regression check,
the polling and query studies, and the run's report."""
