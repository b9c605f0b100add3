"""Backward induction over an acyclic level in two halves: the optimal values first, the
optimal actions later and only for the weight columns that need a policy.

On an acyclic level one Bellman step is exact, so once every level has its values, the
actions of any column follow from them alone (the first action whose Q value is within the
tie tolerance of the state's value): the same actions as a pass that makes them on the way,
because Q is the same product of the same rows and values. The front uses this to make no
policy for the weights whose optimum does not beat their facet.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import scipy.sparse as sp

from prefc.planning.plan import Level

BLOCK = 1 << 17  # Q entries per block of a Bellman step (1 MB of float64)


def row_block(T: sp.csr_matrix, r0: int, r1: int) -> sp.csr_matrix:
    """Rows r0..r1 of T as a CSR matrix sharing T's arrays (no copy of the entries)."""
    a, b = int(T.indptr[r0]), int(T.indptr[r1])
    return sp.csr_matrix((T.data[a:b], T.indices[a:b], T.indptr[r0:r1 + 1] - a),
                         shape=(r1 - r0, T.shape[1]), copy=False)


def q_blocks(level: Level, V: np.ndarray) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    """(states, their Q table (n, c, m)) over the level: all at once where the level's rows
    repeat (each distinct row's product computed once), else a block of about BLOCK
    entries at a time (a block's table stays in cache)."""
    m = V.shape[1]
    if level.distinct[1] is not None:
        Q_all = level.q_values(V)
        for gr in level.groups:
            n = gr.hi - gr.lo
            rows = slice(gr.row_lo, gr.row_lo + gr.c * n)
            yield level.states[gr.lo:gr.hi], Q_all[rows].reshape(n, gr.c, m)
        return
    for gr in level.groups:
        n = gr.hi - gr.lo
        block = max(1, BLOCK // (gr.c * max(m, 1)))
        for lo in range(0, n, block):
            hi = min(n, lo + block)
            T = row_block(level.T, gr.row_lo + gr.c * lo, gr.row_lo + gr.c * hi)
            yield level.states[gr.lo + lo:gr.lo + hi], (T @ V).reshape(hi - lo, gr.c, m)


def _choice_slices(level: Level) -> Iterator[tuple[np.ndarray, list[np.ndarray]]]:
    """Per group of a level whose rows repeat: (states, for each choice j the distinct row
    of every state's j-th choice)."""
    inv = level.distinct[1]
    for gr in level.groups:
        n = gr.hi - gr.lo
        rows = inv[gr.row_lo:gr.row_lo + gr.c * n].reshape(n, gr.c)
        yield level.states[gr.lo:gr.hi], [np.ascontiguousarray(rows[:, j])
                                          for j in range(gr.c)]


def level_values(level: Level, V: np.ndarray) -> None:
    """The level's optimal values (the maximum over each state's choices), in place. Where
    the level's rows repeat, each choice's Q values are gathered from the distinct rows'
    products into one reused buffer (no Q table of every row)."""
    if level.distinct[1] is not None:
        Qu = level.distinct[0] @ V
        for states, choice in _choice_slices(level):
            best = np.take(Qu, choice[0], axis=0)
            q = np.empty_like(best)
            for rows in choice[1:]:
                np.take(Qu, rows, axis=0, out=q)
                np.maximum(best, q, out=best)
            V[states] = best
        return
    for states, Q in q_blocks(level, V):
        best = Q[:, 0, :].copy()
        for j in range(1, Q.shape[1]):
            np.maximum(best, Q[:, j, :], out=best)
        V[states] = best


def level_actions(level: Level, V: np.ndarray, tol: np.ndarray, act_out: np.ndarray) -> None:
    """The level's optimal actions given the optimal values V of every state: per state and
    column the first choice whose Q value is at least V − tol, written to ``act_out``."""
    if level.distinct[1] is not None:
        Qu = level.distinct[0] @ V
        for states, choice in _choice_slices(level):
            act = np.zeros((states.size, V.shape[1]), dtype=act_out.dtype)
            if len(choice) > 1:
                floor = V[states] - tol
                q = np.empty_like(floor)
                for j in range(len(choice) - 1, -1, -1):  # the last write: the first tie
                    np.take(Qu, choice[j], axis=0, out=q)
                    np.copyto(act, j, where=q >= floor)
            act_out[states] = act
        return
    for states, Q in q_blocks(level, V):
        c = Q.shape[1]
        act = np.zeros((states.size, V.shape[1]), dtype=act_out.dtype)
        if c > 1:
            floor = V[states] - tol
            for j in range(c - 1, -1, -1):  # the last write is the first action that ties
                np.copyto(act, j, where=Q[:, j, :] >= floor)
        act_out[states] = act
