"""Products and minimisation of DFAs on shared diagrams (``prefc.logic.diagrams``).

The product is the apply of the two diagrams, pair of nodes by pair of nodes, a BFS
round of product states at a time and a level at a time inside it, memoised across rounds:
its nodes are the distinct pairs met, its leaves the product states. Minimisation is Moore
refinement in which a state's signature is its block and its moves with every leaf
renamed to its block: hash-consing the renamed diagram makes equal moves one node, so a
round is one bottom-up pass over the nodes, whatever the number of guarded edges.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from prefc.logic.budget import current_limits
from prefc.logic.cube_partition import distinct
from prefc.logic.dfa import dense
from prefc.logic.diagrams import (
    Diagrams,
    bucketed,
    count_edges,
    edge_order,
    level_slices,
    next_size,
    rebuilt,
    relabelled,
)

MAX_PAIRS = 1 << 26  # state pairs up to which the dense pair index is used


@dataclass(frozen=True, eq=False)
class DiagramProduct:
    """A reachable product: component states per product state, and its diagram (not yet
    reduced: two pairs of nodes may stand for one function)."""

    comps: np.ndarray
    diagrams: Diagrams


class _Side:
    """One operand over the product's atoms, indexed by ``reference + offset`` (its
    leaves first): the level, the two children, and whether a leaf decides the product."""

    def __init__(self, d: Diagrams, atoms: tuple[str, ...], stop: frozenset[int]) -> None:
        at = {a: i for i, a in enumerate(atoms)}
        onto = np.array([at[a] for a in d.atoms] or [0], dtype=np.int64)
        self.offset = d.n_states
        leaves = np.arange(-d.n_states, 0, dtype=np.int64)
        self.level = np.r_[np.full(d.n_states, len(atoms), dtype=np.int64), onto[d.level]]
        self.lo = np.r_[leaves, d.lo]
        self.hi = np.r_[leaves, d.hi]
        self.stop = np.zeros(len(self.level), dtype=bool)
        self.stop[[~s + self.offset for s in stop]] = True
        self.roots = d.roots
        self.width = len(self.level)


def product(a: Diagrams, b: Diagrams, a_initial: int, b_initial: int,
            stop_a: frozenset[int], stop_b: frozenset[int], atoms: tuple[str, ...]
            ) -> DiagramProduct | None:
    """The reachable synchronous product; states with a component in ``stop_a``/``stop_b``
    are one sink, entered without reading the other's moves (see
    ``prefc.logic.symbolic.product_reach_symbolic``). None where the dense pair index
    would be too large."""
    if a.n_states * b.n_states > MAX_PAIRS:
        return None
    A, B = _Side(a, atoms, stop_a), _Side(b, atoms, stop_b)
    n_atoms = len(atoms)
    state_of = np.full(a.n_states * b.n_states, -1, dtype=np.int64)
    state_of[a_initial * b.n_states + b_initial] = 0
    comps = [np.array([[a_initial, b_initial]], dtype=np.int64)]
    n_known, sink = 1, -1
    known_codes = np.zeros(0, dtype=np.int64)  # every pair of references met, sorted,
    known_refs = np.zeros(0, dtype=np.int64)  # and its reference in the product
    levels, los, his, n_nodes = [], [], [], 0
    root_codes, frontier = [], comps[0]
    limits = current_limits()

    def split(code):
        return code // B.width, code % B.width

    while len(frontier):
        limits.check(n_known)
        roots = (A.roots[frontier[:, 0]] + A.offset) * B.width + B.roots[frontier[:, 1]] \
            + B.offset
        root_codes.append(roots)
        buckets: list[list[np.ndarray]] = [[] for _ in range(n_atoms + 1)]
        _bucketed(buckets, roots, A, B)
        new_codes, children = [], []
        for lvl in range(n_atoms):
            if not buckets[lvl]:
                continue
            code = distinct(np.concatenate(buckets[lvl]))
            code = code[~_member(code, known_codes)]
            u, v = split(code)
            ua, vb = A.level[u] == lvl, B.level[v] == lvl
            u0, u1 = np.where(ua, A.lo[u] + A.offset, u), np.where(ua, A.hi[u] + A.offset, u)
            v0, v1 = np.where(vb, B.lo[v] + B.offset, v), np.where(vb, B.hi[v] + B.offset, v)
            c0, c1 = u0 * B.width + v0, u1 * B.width + v1
            _bucketed(buckets, c0, A, B)
            _bucketed(buckets, c1, A, B)
            new_codes.append((lvl, code))
            children.append((c0, c1))
        # the leaves: pairs of targets, or the sink
        ends = distinct(np.concatenate(buckets[n_atoms])) if buckets[n_atoms] else \
            np.zeros(0, dtype=np.int64)
        ends = ends[~_member(ends, known_codes)]
        u, v = split(ends)
        sunk = A.stop[u] | B.stop[v]
        if sunk.any() and sink < 0:
            sink, n_known = n_known, n_known + 1
            first = (min(stop_a), b_initial) if stop_a else (a_initial, min(stop_b))
            comps.append(np.array([first], dtype=np.int64))
        pair = ~(u[~sunk] - A.offset) * b.n_states + ~(v[~sunk] - B.offset)
        fresh = distinct(pair[state_of[pair] < 0])
        state_of[fresh] = np.arange(n_known, n_known + len(fresh))
        n_known += len(fresh)
        frontier = np.stack([fresh // b.n_states, fresh % b.n_states], axis=1)
        comps.append(frontier)
        end_refs = np.full(len(ends), ~sink, dtype=np.int64)
        end_refs[~sunk] = ~state_of[pair]
        # the nodes of this round, deepest level first, then every reference known
        ids = []
        for lvl, code in reversed(new_codes):
            ids.append((lvl, code, np.arange(n_nodes, n_nodes + len(code))))
            n_nodes += len(code)
        new = np.concatenate([ends, *(c for _, c, _ in ids)])
        new_refs = np.concatenate([end_refs, *(i for _, _, i in ids)])
        order = np.argsort(new)  # merged into the known ones, which are sorted
        at = np.searchsorted(known_codes, new[order])
        known_codes = np.insert(known_codes, at, new[order])
        known_refs = np.insert(known_refs, at, new_refs[order])
        for (lvl, code, _), (c0, c1) in zip(ids, reversed(children), strict=True):
            levels.append(np.full(len(code), lvl, dtype=np.int64))
            los.append(known_refs[np.searchsorted(known_codes, c0)])
            his.append(known_refs[np.searchsorted(known_codes, c1)])
    limits.check(n_known)
    roots = known_refs[np.searchsorted(known_codes, np.concatenate(root_codes))]
    all_comps = np.concatenate(comps)
    if sink >= 0:
        roots = np.insert(roots, sink, ~sink)
    level = np.concatenate(levels) if levels else np.zeros(0, dtype=np.int64)
    lo = np.concatenate(los) if los else level
    hi = np.concatenate(his) if his else level
    # deepest level first across the rounds
    order = np.argsort(-level, kind="stable")
    index = np.empty(len(order), dtype=np.int64)
    index[order] = np.arange(len(order))

    leaves = ~np.arange(len(all_comps), dtype=np.int64)

    def moved(refs):
        return relabelled(refs, index, leaves)

    return DiagramProduct(all_comps, Diagrams(atoms, level[order], moved(lo[order]),
                                              moved(hi[order]), moved(roots)))


def _bucketed(buckets: list[list[np.ndarray]], code: np.ndarray, A: _Side, B: _Side
              ) -> None:
    """Append each pair of references to the bucket of the level it branches at (the
    last bucket: a pair of leaves, or one that decides the product)."""
    u, v = code // B.width, code % B.width
    lvl = np.minimum(A.level[u], B.level[v])
    lvl[A.stop[u] | B.stop[v]] = len(buckets) - 1
    bucketed(buckets, lvl, code)


def _member(codes: np.ndarray, known: np.ndarray) -> np.ndarray:
    """Which of ``codes`` are in the sorted array ``known``."""
    if not len(known):
        return np.zeros(len(codes), dtype=bool)
    at = np.minimum(np.searchsorted(known, codes), len(known) - 1)
    return known[at] == codes


def minimal(d: Diagrams, output: np.ndarray, initial: int
            ) -> tuple[Diagrams, np.ndarray, int | None]:
    """The minimal Moore machine on ``output`` of the states of ``d``, reachable from
    ``initial``, numbered in canonical BFS order (a state's targets in the order of their
    least letters, as ``prefc.logic.symbolic.canonical_quotient``), one original state
    per new state, and its guarded edges if counted for the limits (held to them before
    the numbering, which reads every state's edges until all states are numbered)."""
    n_atoms, n = len(d.atoms), d.n_states
    states = np.arange(n, dtype=np.int64)
    level, lo, hi, roots = rebuilt(d.level, d.lo, d.hi, d.roots, states, n_atoms)
    block = dense(np.asarray(output))
    count = int(block.max()) + 1 if n else 0
    while True:  # until a round splits no block: its rebuild is then the quotient's
        q_level, q_lo, q_hi, moves = rebuilt(level, lo, hi, roots, block, n_atoms)
        new = dense(block * (len(level) + n + 1) + (moves + n))
        new_count = int(new.max()) + 1 if n else 0
        if new_count == count:
            break
        block, count = new, new_count
    rep = np.full(count, -1, dtype=np.int64)
    rep[block[::-1]] = states[::-1]  # the first member of each block
    quotient = Diagrams(d.atoms, q_level, q_lo, q_hi, moves[rep])
    start = int(block[initial])
    kept, reached = _reached(quotient, start)
    n_edges = held_to_limits(Diagrams(d.atoms, q_level, q_lo, q_hi, quotient.roots[reached]))
    order = _canonical_order(quotient, start, len(reached))
    new_id = np.full(count, -1, dtype=np.int64)
    new_id[order] = np.arange(len(order))
    index = np.cumsum(kept) - 1

    new_leaf = ~new_id

    def renamed(refs):
        return relabelled(refs, index, new_leaf)

    out = Diagrams(d.atoms, q_level[kept], renamed(q_lo[kept]), renamed(q_hi[kept]),
                   renamed(quotient.roots[order]))
    return out, rep[order], n_edges


def held_to_limits(d: Diagrams) -> int | None:
    """Check the states and guarded edges of ``d`` against the limits in force; the edge
    count, if the limits have one (counting stops above it)."""
    limits = current_limits()
    n_edges = None if limits.max_edges is None else count_edges(d, limits.max_edges)
    limits.check(d.n_states, n_edges or 0)
    return n_edges


def _canonical_order(d: Diagrams, start: int, n_reached: int) -> np.ndarray:
    """The ``n_reached`` states reachable from ``start``, in canonical BFS order."""
    new_id = np.full(d.n_states, -1, dtype=np.int64)
    new_id[start] = 0
    order = [np.array([start], dtype=np.int64)]
    queue, head, count, size = order[0], 0, 1, 1
    while count < n_reached and head < len(queue):
        batch = queue[head:head + size]
        _, leaf = edge_order(d, batch)
        size = next_size(size, len(leaf))
        fresh = leaf[new_id[leaf] < 0]
        uniq, first = np.unique(fresh, return_index=True)
        fresh = uniq[np.argsort(first, kind="stable")]
        new_id[fresh] = np.arange(count, count + len(fresh))
        count += len(fresh)
        order.append(fresh)
        queue = np.concatenate([queue, fresh])
        head += len(batch)
    return np.concatenate(order)


def _reached(d: Diagrams, start: int) -> tuple[np.ndarray, np.ndarray]:
    """Which nodes lie below the states reachable from ``start``, and those states: a BFS
    over states in which each node is visited once."""
    seen_node = np.zeros(d.n_nodes, dtype=bool)
    seen_state = np.zeros(d.n_states, dtype=bool)
    seen_state[start] = True
    frontier = np.array([start], dtype=np.int64)
    slices = level_slices(d.level, len(d.atoms))
    while len(frontier):
        refs = d.roots[frontier]
        mark = np.zeros(d.n_nodes, dtype=bool)
        mark[refs[refs >= 0]] = True
        leaves = [~refs[refs < 0]]
        for _, start_, end in reversed(slices):  # from the top level down
            here = np.flatnonzero(mark[start_:end] & ~seen_node[start_:end]) + start_
            seen_node[here] = True
            for child in (d.lo[here], d.hi[here]):
                mark[child[child >= 0]] = True
                leaves.append(~child[child < 0])
        reached = distinct(np.concatenate(leaves))
        frontier = reached[~seen_state[reached]]
        seen_state[frontier] = True
    return seen_node, np.flatnonzero(seen_state)

