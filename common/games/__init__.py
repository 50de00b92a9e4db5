"""Board games with a copyable simulator, for AlphaZero search (see `zenzero.search.loops.Game`)."""
