"""Gait optimisation and batch runs: evaluation harness, execution backends (a local process pool
or Ray), the search space, the CMA-ES driver and its report."""
