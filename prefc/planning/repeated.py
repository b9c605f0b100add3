"""Dropping repeated choices: a state's choice row equal to an earlier row of the same state.

A move into a wall is the same distribution as staying; on the garden a fifth of the product's
rows repeat an earlier row of their state. Weighted sums never need such a row: its Q values
equal the earlier row's, and ties go to the first row. So the front is solved without them
(fewer rows to maximise over), and its policies map back to the original local actions.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from prefc.planning.plan import ROW_CLASSES_MAX_NNZ, row_classes
from prefc.planning.product import ProductMDP


@dataclass
class WithoutRepeats:
    """The product without its repeated choices, and where its rows sit in the original."""

    original: ProductMDP
    product: ProductMDP
    original_local: np.ndarray  # per row of ``product``: its local action in ``original``

    def action_map(self, dtype: np.dtype) -> Callable[[np.ndarray], np.ndarray]:
        """A map of blocks of local actions of ``product`` (b × n_states, ``dtype``, -1 kept)
        to local actions of the original product: a gather from a (max choices + 1) ×
        n_states table. Its result type also holds the original's largest local action."""
        n = self.product.n_states
        counts = np.diff(self.product.row_starts)
        top = int(np.diff(self.original.row_starts).max(initial=1))
        out_dtype = np.result_type(dtype, np.min_scalar_type(-top))
        table = np.full((int(counts.max(initial=0)) + 1, n), -1, dtype=out_dtype)
        owner = np.repeat(np.arange(n), counts)
        table[np.arange(owner.size) - self.product.row_starts[owner] + 1, owner] = \
            self.original_local  # table[a + 1, s]: original local action of a at s
        flat, column = table.ravel(), np.arange(n, dtype=np.intp)

        def mapped(actions: np.ndarray) -> np.ndarray:
            index = actions.astype(np.intp)
            index += 1
            index *= n
            index += column
            return np.take(flat, index)

        return mapped

    def original_actions(self, actions: np.ndarray, block: int = 32) -> np.ndarray:
        """Local actions of ``product`` (u × n_states, -1 kept) as local actions of the
        original product, ``block`` rows at a time (their flat indices stay in cache)."""
        mapped = self.action_map(actions.dtype)
        parts = [mapped(actions[lo:lo + block]) for lo in range(0, actions.shape[0], block)]
        return np.concatenate(parts) if parts else mapped(actions)

def drop_repeated_choices(product: ProductMDP) -> WithoutRepeats | None:
    """The product without the rows that repeat an earlier row of their state, or None when
    no row repeats (or the product is too large to classify its rows: ROW_CLASSES_MAX_NNZ)."""
    if product.n_choices == 0 or product.transitions.nnz > ROW_CLASSES_MAX_NNZ:
        return None
    cls = row_classes(product.transitions)
    owner = product.choice_state()
    _, first = np.unique(owner * (int(cls.max()) + 1) + cls, return_index=True)
    if first.size == product.n_choices:
        return None
    kept = np.sort(first)  # rows stay grouped by state, in their order
    counts = np.bincount(owner[kept], minlength=product.n_states)
    reduced = dataclasses.replace(
        product,
        transitions=product.transitions[kept],
        row_starts=np.concatenate([[0], np.cumsum(counts)]).astype(np.int64),
        choice_actions=product.choice_actions[kept],
        choice_mdp_row=product.choice_mdp_row[kept],
    )
    return WithoutRepeats(product, reduced, kept - product.row_starts[owner[kept]])
