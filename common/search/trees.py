"""The batched search trees behind one validated interface: the compiled core, or the Python reference.

`SearchTrees` checks every argument (dtype, shape, finiteness) and raises ValueError naming it, then
calls `zenzero.search._core.Batch` (C++, GIL released) or, where the core is not built, the Python
`ReferenceBatch`, logging once that it fell back.
"""

from __future__ import annotations

import logging

import numpy as np

from zenzero.search.reference import ReferenceBatch
from zenzero.search.types import SearchParams

log = logging.getLogger("zenzero.search")

try:
    from zenzero.search import _core
except ImportError as exc:  # the extension was not built (an install without a compiler)
    _core = None
    _IMPORT_ERROR = str(exc)
else:
    _IMPORT_ERROR = ""

_warned = False


def default_implementation() -> str:
    """Returns "core" when the C++ core is importable, else "reference"."""
    return "core" if _core is not None else "reference"


def _check(name: str, value, dtype, shape: tuple) -> np.ndarray:
    """Checks type, dtype and shape; both implementations check finiteness themselves (logits may be -inf,
    an impossible slot; nothing may be NaN)."""
    if not isinstance(value, np.ndarray):
        raise ValueError(f"{name}: expected a numpy array of {np.dtype(dtype)}, got {type(value).__name__}")
    if value.dtype != dtype:
        raise ValueError(f"{name}: expected dtype {np.dtype(dtype)}, got {value.dtype}")
    if value.shape != shape:
        raise ValueError(f"{name}: expected shape {shape}, got {value.shape}")
    return value if value.flags.c_contiguous else np.ascontiguousarray(value)


class SearchTrees:
    """B trees of `width` slots each, searched with one `SearchParams`."""

    def __init__(self, batch: int, width: int, params: SearchParams, *, stochastic: bool = False,
                 implementation: str | None = None):
        global _warned
        if not isinstance(batch, int) or batch < 1:
            raise ValueError(f"batch: expected an integer >= 1, got {batch!r}")
        if not isinstance(width, int) or width < 1:
            raise ValueError(f"width: expected an integer >= 1, got {width!r}")
        implementation = implementation or default_implementation()
        if implementation == "core" and _core is None:
            raise ValueError(f"implementation: the C++ core is not built ({_IMPORT_ERROR})")
        if implementation not in ("core", "reference"):
            raise ValueError(f"implementation: expected 'core' or 'reference', got {implementation!r}")
        if implementation == "reference" and _core is None and not _warned:
            log.warning("the C++ search core is not built (%s); using the slow Python reference", _IMPORT_ERROR)
            _warned = True
        cls = _core.Batch if implementation == "core" else ReferenceBatch
        self.batch, self.width, self.params, self.implementation = batch, width, params, implementation
        self._trees = cls(batch, width, params.num_simulations, params.discount, params.pb_c_init, params.pb_c_base,
                          params.gumbel, params.max_considered, params.maxvisit_init, params.value_scale,
                          params.value_prefix_horizon > 0, stochastic, params.q_range_floor)
        # views of the last traversal (the core's buffers: no copy per simulation)
        self.leaf_parent = self._trees.leaf_parent
        self.leaf_slot = self._trees.leaf_slot
        self.new_node = self._trees.new_node
        self.needs_eval = self._trees.needs_eval
        self.parent_chance = self._trees.parent_chance
        self.depth = self._trees.depth
        # the same nodes as rows of a node-major [(num_simulations + 1) * B] table: node * B + b
        self.leaf_parent_row = self._trees.leaf_parent_row
        self.new_node_row = self._trees.new_node_row
        if implementation == "core":  # the core checks these arguments itself, with the same messages
            self.traverse = self._trees.traverse
            self.expand = self._trees.expand

    def reset(self, logits: np.ndarray, values: np.ndarray, legal: np.ndarray, to_play: np.ndarray | None = None,
              gumbel: np.ndarray | None = None) -> None:
        """Starts new searches: logits [B, W] float32, values [B] float32, legal [B, W] bool,
        to_play [B] int8 (-1 one player, else 0 or 1), gumbel [B, W] float32 (Gumbel rule)."""
        b, w = self.batch, self.width
        logits = _check("logits", logits, np.float32, (b, w))
        values = _check("values", values, np.float32, (b,))
        legal = _check("legal", legal, np.bool_, (b, w))
        if not legal.any(axis=1).all():
            raise ValueError("legal: every root needs at least one legal action")
        if np.isneginf(logits[legal]).any():
            raise ValueError("logits: -inf on a legal action")
        if to_play is None:
            to_play = np.full(b, -1, np.int8)
        to_play = _check("to_play", to_play, np.int8, (b,))
        if ((to_play < -1) | (to_play > 1)).any():
            raise ValueError("to_play: expected -1 (one player), 0 or 1")
        if gumbel is not None:
            gumbel = _check("gumbel", gumbel, np.float32, (b, w))
        self._trees.reset(logits, values, legal, to_play, gumbel)

    def traverse(self) -> None:
        """Walks every tree to a leaf; the views leaf_parent, leaf_slot, ... then describe the leaves."""
        self._trees.traverse()

    def expand(self, logits: np.ndarray, values: np.ndarray, rewards: np.ndarray, legal: np.ndarray | None = None,
               terminal: np.ndarray | None = None, reset: np.ndarray | None = None) -> None:
        """Adds the evaluated leaves and backs up: logits [B, W] float32, values and rewards (value
        prefixes with a value-prefix horizon) [B] float32, legal [B, W] / terminal [B] / reset [B] bool."""
        b, w = self.batch, self.width
        logits = _check("logits", logits, np.float32, (b, w))
        values = _check("values", values, np.float32, (b,))
        rewards = _check("rewards", rewards, np.float32, (b,))
        if legal is not None:
            legal = _check("legal", legal, np.bool_, (b, w))
        if terminal is not None:
            terminal = _check("terminal", terminal, np.bool_, (b,))
        if reset is not None:
            reset = _check("reset", reset, np.bool_, (b,))
        self._trees.expand(logits, values, rewards, legal, terminal, reset)

    def path_slots(self, max_depth: int) -> np.ndarray:
        """Returns the slots chosen from each root to its leaf [B, max_depth], padded with -1."""
        return self._trees.path_slots(int(max_depth))

    def results(self):
        """Returns (visit counts [B, W], root values [B], root Q [B, W], policy [B, W], action [B])."""
        return self._trees.results()
