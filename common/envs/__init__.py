"""Environments behind one interface: specs of observations and actions, the base types (`base`), adapters for
gymnasium and for the two-player games of `zenzero.games`, the factory that picks one for `env.id`, and the
batch stepping loop shared by collectors and evaluation."""
