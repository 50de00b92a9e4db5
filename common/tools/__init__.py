"""Operator tools: the launcher, the live monitor, learning-curve plots, the run log and `zenzero eval`."""
