"""Shrinking a MOMDP before many weighted sums: states whose value vector no policy can change.

A state from which every reachable terminal state has the same objective membership (the
same row of the membership matrix) is worth that row under every policy. Such a state is
replaced by a terminal state of that class: the reduced product has exactly the achievable
value vectors of the full one (at every kept state), with fewer states and transitions. On
the garden about 45% of the product states go, and a third of the transitions.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from prefc.planning.objectives import membership
from prefc.planning.plan import Plan
from prefc.planning.product import ProductMDP

MAX_CLASSES = 62  # membership classes kept as bits of an int64


@dataclass
class Reduction:
    """The reduced product and its objectives, and how its states sit in the full one.

    The determined states entered from kept states (the *boundary*) become terminal states,
    one per distinct distribution over the nodes (first choices at every determined state),
    of extra nodes ``n_nodes + j`` that belong to the objectives of their class; the other
    determined states go. ``boundary_outcomes[j]`` is extra node j's node distribution."""

    full: ProductMDP
    product: ProductMDP
    objectives: list[frozenset[int]]
    keep: np.ndarray  # full ids of the reduced states, sorted
    filled: np.ndarray  # full ids of the determined states the boundary reaches (first choice)
    boundary_outcomes: np.ndarray  # (n_extra_nodes, n_nodes)

    def action_map(self, dtype: np.dtype) -> Callable[[np.ndarray], np.ndarray]:
        """A map of blocks of reduced local actions (b × n_reduced, ``dtype``) to full ones:
        the first choice at the determined states the boundary reaches, -1 at the other
        determined states (one gather per block)."""
        n = self.product.n_states
        src = np.full(self.full.n_states, n, dtype=np.int64)  # column n: -1, n + 1: 0
        src[self.keep] = np.arange(n)
        src[self.filled] = n + 1
        pad = np.array([-1, 0], dtype=dtype)

        def mapped(actions: np.ndarray) -> np.ndarray:
            ext = np.concatenate([actions, np.broadcast_to(pad, (actions.shape[0], 2))],
                                 axis=1)
            return np.take(ext, src, axis=1)

        return mapped

    def full_actions(self, actions: np.ndarray, block: int = 64) -> np.ndarray:
        """Reduced local actions (u × n_reduced) as full ones (:meth:`action_map`), a block
        of rows at a time (a gather per block stays in cache)."""
        mapped = self.action_map(actions.dtype)
        out = np.empty((actions.shape[0], self.full.n_states), dtype=actions.dtype)
        for lo in range(0, actions.shape[0], block):
            out[lo:lo + block] = mapped(actions[lo:lo + block])
        return out

    def full_outcomes(self, outcomes: np.ndarray) -> np.ndarray:
        """P(ending in node j) over the real nodes, from the reduced product's outcomes."""
        n = self.full.n_nodes
        return outcomes[:, :n] + outcomes[:, n:] @ self.boundary_outcomes


def _reachable_classes(product: ProductMDP, plan: Plan, cls: np.ndarray) -> np.ndarray:
    """Bit mask per state of the membership classes of the terminal states it can reach
    (an acyclic plan: one pass, level by level)."""
    mask = np.zeros(product.n_states, dtype=np.int64)
    mask[product.terminal_states] = np.left_shift(1, cls[product.terminal_node])
    for level in plan.levels:
        rows = np.bitwise_or.reduceat(mask[level.T.indices], level.T.indptr[:-1])
        mask[level.states] = np.bitwise_or.reduceat(rows, level.base)
    return mask


def _first_choice_outcomes(product: ProductMDP, plan: Plan, determined: np.ndarray
                           ) -> np.ndarray:
    """(n_states, n_nodes): each determined state's node distribution, first choices."""
    D = np.zeros((product.n_states, product.n_nodes))
    D[product.terminal_states, product.terminal_node] = 1.0
    for level in plan.levels:
        pick = np.flatnonzero(determined[level.states])
        if pick.size:
            D[level.states[pick]] = level.T[level.base[pick]] @ D
    return D


def _filled(product: ProductMDP, plan: Plan, boundary: np.ndarray, determined: np.ndarray
            ) -> np.ndarray:
    """The determined states reached from the boundary when taking first choices."""
    reach = np.zeros(product.n_states, dtype=bool)
    reach[boundary] = True
    for level in reversed(plan.levels):  # from the initial side towards the terminals
        pick = np.flatnonzero(reach[level.states] & determined[level.states])
        if pick.size:
            reach[level.T[level.base[pick]].indices] = True
    return np.flatnonzero(reach & determined)


def reduce_determined(product: ProductMDP, plan: Plan,
                      objectives: list[frozenset[int]]) -> Reduction | None:
    """The product without its determined states, or None when that removes nothing, the
    initial state itself is determined, or the plan has cycles."""
    memb = membership(objectives, product.n_nodes)
    rows, cls = np.unique(memb, axis=0, return_inverse=True)
    if not plan.acyclic or rows.shape[0] > MAX_CLASSES or any(
            (np.diff(lv.T.indptr) == 0).any() or lv.base is None for lv in plan.levels):
        return None
    cls = cls.reshape(-1)
    mask = _reachable_classes(product, plan, cls)
    term = product.is_terminal()
    determined = (mask != 0) & ((mask & (mask - 1)) == 0) & ~term
    if not determined.any() or determined[product.initial]:
        return None
    kept = np.flatnonzero(~determined & ~term)
    counts = np.diff(product.row_starts)[kept]
    choice = (np.repeat(product.row_starts[kept] - (np.cumsum(counts) - counts), counts)
              + np.arange(int(counts.sum())))
    T = product.transitions[choice]
    succ = np.zeros(product.n_states, dtype=bool)
    succ[T.indices] = True
    boundary = np.flatnonzero(succ & determined)
    # boundary states with the same node distribution share one terminal state (and node)
    D = _first_choice_outcomes(product, plan, determined)[boundary]
    dist, first, group = np.unique(D, axis=0, return_index=True, return_inverse=True)
    group = group.reshape(-1)
    ends = np.union1d(product.terminal_states, boundary[first])
    keep = np.union1d(kept, ends)
    new_id = np.full(product.n_states, -1, dtype=np.int64)
    new_id[keep] = np.arange(keep.size)
    new_id[boundary] = new_id[boundary[first][group]]
    node = np.empty(product.n_states, dtype=np.int64)
    node[product.terminal_states] = product.terminal_node
    node[boundary[first]] = product.n_nodes + np.arange(first.size)
    memb_fake = (dist > 0).astype(np.float64) @ memb  # a distribution's class row (>0: member)
    objs = [frozenset(obj) | frozenset((product.n_nodes + np.flatnonzero(memb_fake[:, i] > 0)
                                        ).tolist()) for i, obj in enumerate(objectives)]
    T = sp.csr_matrix((T.data, new_id[T.indices], T.indptr), shape=(choice.size, keep.size))
    T.sum_duplicates()
    reduced = ProductMDP(
        transitions=T,
        row_starts=np.concatenate([[0], np.cumsum(np.where(
            np.isin(keep, kept), np.diff(product.row_starts)[keep], 0))]).astype(np.int64),
        choice_actions=product.choice_actions[choice],
        choice_mdp_row=product.choice_mdp_row[choice],
        action_names=product.action_names,
        initial=int(new_id[product.initial]),
        mdp_state=product.mdp_state[keep],
        pdfa_state=product.pdfa_state[keep],
        terminal_states=new_id[ends],
        terminal_node=node[ends],
        n_nodes=product.n_nodes + first.size,
        node_edges=product.node_edges,
        n_pdfa_states=product.n_pdfa_states,
    )
    return Reduction(product, reduced, objs, keep, _filled(product, plan, boundary, determined),
                     dist)
