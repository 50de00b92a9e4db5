"""Environments behind one interface: specs of observations and actions, adapters for gymnasium and for
the two-player games of `zenzero.games`, and the batch stepping loop shared by collectors and evaluation."""
