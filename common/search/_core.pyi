"""Typed stub of the compiled search core (common/search/core/bindings.cpp); keep in step with it.

Use it through zenzero.search.SearchTrees, which validates the arguments of reset and picks the
implementation. Shapes: B trees, W slots per node (actions, sampled actions or chance outcomes).
"""

import numpy as np
import numpy.typing as npt

class Batch:
    def __init__(self, batch: int, width: int, num_simulations: int, discount: float, pb_c_init: float,
                 pb_c_base: float, gumbel: bool, max_considered: int, maxvisit_init: float, value_scale: float,
                 value_prefix: bool, stochastic: bool, q_range_floor: float = 0.0) -> None: ...
    def reset(self, logits: npt.NDArray[np.float32], values: npt.NDArray[np.float32],
              legal: npt.NDArray[np.bool_], to_play: npt.NDArray[np.int8],
              gumbel: npt.NDArray[np.float32] | None = None) -> None:
        """Starts B searches: logits/legal/gumbel [B, W], values/to_play [B]."""
    def traverse(self) -> None:
        """Walks every tree to a leaf; the leaf_* views then describe the leaves."""
    def expand(self, logits: npt.NDArray[np.float32], values: npt.NDArray[np.float32],
               rewards: npt.NDArray[np.float32], legal: npt.NDArray[np.bool_] | None = None,
               terminal: npt.NDArray[np.bool_] | None = None, reset: npt.NDArray[np.bool_] | None = None) -> None:
        """Adds the evaluated leaves and backs up: logits/legal [B, W], values/rewards/terminal/reset [B]."""
    def path_slots(self, max_depth: int) -> npt.NDArray[np.int64]:
        """Slots from each root to its leaf [B, max_depth], padded with -1."""
    def results(self) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.float64], npt.NDArray[np.float64],
                               npt.NDArray[np.float64], npt.NDArray[np.int64]]:
        """(visit counts [B, W], root values [B], root Q [B, W], policy [B, W], action [B])."""
    # views of the last traversal, overwritten by the next traverse()
    @property
    def leaf_parent(self) -> npt.NDArray[np.int64]: ...      # [B] node whose slot is expanded (or revisited)
    @property
    def leaf_slot(self) -> npt.NDArray[np.int64]: ...        # [B] slot chosen there (-1 on a revisit)
    @property
    def new_node(self) -> npt.NDArray[np.int64]: ...         # [B] id the new node gets
    @property
    def needs_eval(self) -> npt.NDArray[np.bool_]: ...       # [B] False where a terminal node was revisited
    @property
    def parent_chance(self) -> npt.NDArray[np.bool_]: ...    # [B] the leaf's parent is a chance node
    @property
    def depth(self) -> npt.NDArray[np.int32]: ...            # [B] depth of the new node
    @property
    def leaf_parent_row(self) -> npt.NDArray[np.int64]: ...  # [B] leaf_parent * B + b
    @property
    def new_node_row(self) -> npt.NDArray[np.int64]: ...     # [B] new_node * B + b
    @property
    def batch(self) -> int: ...
    @property
    def width(self) -> int: ...
