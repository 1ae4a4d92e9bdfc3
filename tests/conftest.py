"""Shared test setup: matplotlib draws off-screen (Agg), no display needed."""

import matplotlib

matplotlib.use("Agg")
