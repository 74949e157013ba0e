"""Many runs at once: benchmark suites, robustness sweeps, and the executors that run their items
(a local process pool, or Ray tasks on a cluster)."""
