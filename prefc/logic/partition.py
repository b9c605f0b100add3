"""Moore minimisation of guarded edges, all states at once (the large automata).

Signature refinement in rounds, vectorised with numpy: per round, the edges sorted by state
and target block give each state's signature (per target block, the union of the guards
into it), and states are regrouped by a hash of it, checked exactly. Guard unions are the
only per-edge work left, and they are kept across rounds (see ``exact_blocks``).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from prefc.logic.dfa import dense
from prefc.logic.guards import Guard, GuardSpace

_RNG = np.random.default_rng(20261216)
_WEIGHTS = _RNG.integers(1, 2**63, size=5, dtype=np.uint64) | np.uint64(1)


def runs(codes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The runs of equal values in a sorted array: each run's start and end (exclusive)."""
    head = np.empty(len(codes), dtype=bool)
    head[:1] = True
    np.not_equal(codes[1:], codes[:-1], out=head[1:])
    starts = np.flatnonzero(head)
    return starts, np.append(starts[1:], len(codes))


def ranges(start: np.ndarray, count: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The concatenated ranges ``start[i] .. start[i] + count[i]`` and the owner of each."""
    total = int(count.sum())
    owner = np.repeat(np.arange(len(count), dtype=np.int64), count)
    offset = np.arange(total, dtype=np.int64) - np.repeat(np.cumsum(count) - count, count)
    return start[owner] + offset, owner


def bfs_order(edge_start: np.ndarray, tgt: np.ndarray, root: int, n_blocks: int
              ) -> tuple[np.ndarray, np.ndarray]:
    """The canonical BFS numbering of blocks whose out-edges ``edge_start[b] ..
    edge_start[b + 1]`` go to ``tgt``: from ``root``, per layer the fresh targets in order
    of first appearance. Returns the reachable blocks in that order and each block's new
    number (-1 if unreached)."""
    new_id = np.full(n_blocks, -1, dtype=np.int64)
    new_id[root] = 0
    order = [np.array([root], dtype=np.int64)]
    frontier, count = order[0], 1
    while len(frontier):
        idx, _ = ranges(edge_start[frontier], edge_start[frontier + 1] - edge_start[frontier])
        seen = tgt[idx]
        fresh = seen[new_id[seen] < 0]
        if not len(fresh):
            break
        uniq, first_at = np.unique(fresh, return_index=True)
        frontier = uniq[np.argsort(first_at, kind="stable")]
        new_id[frontier] = np.arange(count, count + len(frontier))
        count += len(frontier)
        order.append(frontier)
    return np.concatenate(order), new_id


class FlatEdges:
    """The guarded edges of an automaton as arrays: ``src``/``tgt`` per edge (sorted by
    ``src``), the guards and their node keys."""

    def __init__(self, edges: Sequence[Sequence[tuple[int, Guard]]], space: GuardSpace
                 ) -> None:
        self.n = len(edges)
        sizes = np.fromiter((len(e) for e in edges), np.int64, self.n)
        total = int(sizes.sum())
        self.src = np.repeat(np.arange(self.n, dtype=np.int64), sizes)
        self.tgt = np.fromiter((t for e in edges for t, _ in e), np.int64, total)
        self.guards = [g for e in edges for _, g in e]
        self.keys = np.fromiter(map(int, self.guards), np.int64, total)
        self.true: Guard = space.true
        self.false: Guard = space.false

    @classmethod
    def from_arrays(cls, n: int, src: np.ndarray, tgt: np.ndarray, guards: list[Guard],
                    space: GuardSpace) -> FlatEdges:
        """Edges given as arrays already (``src`` non-decreasing)."""
        flat = cls([], space)
        flat.n, flat.src, flat.tgt, flat.guards = n, src, tgt, guards
        flat.keys = np.fromiter(map(int, guards), np.int64, len(guards))
        return flat


def _mix(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """A 64-bit hash of pairs (splitmix-style finaliser of a linear combination)."""
    with np.errstate(over="ignore"):
        x = a.astype(np.uint64) * _WEIGHTS[0] + b.astype(np.uint64) * _WEIGHTS[1]
        x ^= x >> np.uint64(31)
        x *= _WEIGHTS[2]
        x ^= x >> np.uint64(29)
    return x


def exact_blocks(flat: FlatEdges, block: np.ndarray) -> np.ndarray:
    """The coarsest partition refining ``block`` and stable under every letter: rounds of
    signature refinement over all states at once.

    A signature is the block with, per target block, the union of the guards into it,
    compared by node keys; states are grouped by a hash of it and the grouping checked pair
    by pair, so a collision costs time, never a wrong merge. The unions are kept from round
    to round: only those into a block that split are new, and of the parts one state sees
    of a split block, the largest is the old union minus the others (Hopcroft's trick),
    so a round pays guard operations only for edges into the smaller parts. Guards are
    handled as indices into a pool (the edges' guards, then every union made), so that
    everything but the unions themselves is numpy."""
    src, tgt, n = flat.src, flat.tgt, flat.n
    count = int(block.max()) + 1 if n else 0
    width = n + 1  # pairs (state, block) encoded as state * width + block
    pool = _Pool(flat)
    # round 0: one block of all states, into which every state's union is true
    prev_code = np.arange(n, dtype=np.int64) * width
    prev_gid = np.full(n, pool.add(flat.true), dtype=np.int64)
    parent = np.zeros(count, dtype=np.int64)
    split = np.ones(1, dtype=bool)
    while count < n:
        to_block = block[tgt]
        code = src * count + to_block
        order = np.argsort(code, kind="stable")
        s_src, s_blk, s_code = src[order], to_block[order], code[order]
        starts, ends = runs(s_code)
        p_src, p_blk = s_src[starts], s_blk[starts]
        old = parent[p_blk]
        at_prev = np.searchsorted(prev_code, p_src * width + old)
        p_gid = prev_gid[at_prev]
        _split_unions(pool, order, starts, ends, p_src, old, split[old], p_gid)
        p_key = pool.keys_of(p_gid)
        state_start = np.flatnonzero(np.r_[True, p_src[1:] != p_src[:-1]])
        n_pairs = np.diff(np.r_[state_start, len(p_src)])
        with np.errstate(over="ignore"):
            h = np.add.reduceat(_mix(p_blk, p_key), state_start)
            h ^= block.astype(np.uint64) * _WEIGHTS[3] + n_pairs.astype(np.uint64) * _WEIGHTS[4]
        new = _checked(dense(h), block, n_pairs, state_start, p_src, p_blk, p_key)
        new_count = int(new.max()) + 1
        if new_count <= count:
            break
        parent = np.zeros(new_count, dtype=np.int64)
        parent[new] = block
        split = np.bincount(parent, minlength=count) > 1
        block, count = new, new_count
        prev_code, prev_gid = p_src * width + p_blk, p_gid
    return block


class _Pool:
    """Guards by index: the edges' (0 ..), then each union made, with their node keys."""

    def __init__(self, flat: FlatEdges) -> None:
        self.guards = list(flat.guards)
        self.edge_keys = flat.keys
        self.extra_keys: list[int] = []
        self.false = flat.false

    def add(self, g: Guard) -> int:
        self.guards.append(g)
        self.extra_keys.append(int(g))
        return len(self.guards) - 1

    def keys_of(self, gid: np.ndarray) -> np.ndarray:
        table = np.concatenate([self.edge_keys, np.asarray(self.extra_keys, np.int64)])
        return table[gid]


def _split_unions(pool: _Pool, order: np.ndarray, starts: np.ndarray, ends: np.ndarray,
                  p_src: np.ndarray, old: np.ndarray, split: np.ndarray, p_gid: np.ndarray
                  ) -> None:
    """Fill in the unions (``p_gid``) of the pairs into parts of split blocks; the others
    keep the previous round's. A family is the pairs of one state into the parts of one
    old block: a lone pair keeps the old union; otherwise the largest is the old union
    minus the rest where that is cheaper than its own union."""
    todo = np.flatnonzero(split)
    if not len(todo):
        return
    sizes = ends - starts
    todo = todo[np.lexsort((-sizes[todo], old[todo], p_src[todo]))]
    fam = p_src[todo] * (int(old.max()) + 1) + old[todo]
    head = np.flatnonzero(np.r_[True, fam[1:] != fam[:-1]])
    members = np.diff(np.r_[head, len(todo)])
    keep = members > 1
    head, members = head[keep], members[keep]
    if not len(head):
        return
    family_start = np.r_[0, np.cumsum(members)[:-1]]
    pos = np.repeat(head - family_start, members) + np.arange(int(members.sum()))
    pairs = todo[pos]  # pairs of families of two or more, the largest first in each
    # the largest by subtraction where its own union would cost more guard operations
    subtract = sizes[todo[head]] - 1 > members + 1
    by_subtraction = np.zeros(len(pairs), dtype=bool)
    by_subtraction[family_start[subtract]] = True
    old_gid = p_gid[pairs[family_start[subtract]]]  # before the family's unions change it
    direct = pairs[~by_subtraction]
    single = direct[sizes[direct] == 1]
    p_gid[single] = order[starts[single]]  # a lone edge: its own guard
    guards = pool.guards
    order_l = order.tolist()
    starts_l, ends_l = starts.tolist(), ends.tolist()
    for i in direct[sizes[direct] > 1].tolist():
        idx = order_l[starts_l[i]:ends_l[i]]
        g = guards[idx[0]]
        for j in idx[1:]:
            g = g | guards[j]
        p_gid[i] = pool.add(g)
    for f, before in zip(np.flatnonzero(subtract).tolist(), old_gid.tolist(), strict=True):
        lo = int(family_start[f])
        rest = pool.false
        for i in pairs[lo + 1:lo + int(members[f])].tolist():
            rest = rest | guards[p_gid[i]]
        largest = int(pairs[lo])
        p_gid[largest] = pool.add(guards[before] & ~rest)


def _checked(cand: np.ndarray, block: np.ndarray, n_pairs: np.ndarray,
             state_start: np.ndarray, p_src: np.ndarray, p_blk: np.ndarray,
             p_key: np.ndarray) -> np.ndarray:
    """``cand`` with every group whose members' signatures are not all the same (a hash
    collision) split exactly."""
    _, rep_first = np.unique(cand, return_index=True)
    rep = rep_first[cand]  # one member per group, for every state
    bad = (block != block[rep]) | (n_pairs != n_pairs[rep])
    offset = np.arange(len(p_src)) - state_start[p_src]
    rep_pos = state_start[rep[p_src]] + np.minimum(offset, n_pairs[rep[p_src]] - 1)
    differs = (p_blk != p_blk[rep_pos]) | (p_key != p_key[rep_pos])
    bad[p_src[differs]] = True
    if not bad.any():
        return cand
    out = cand.copy()
    next_id = int(cand.max()) + 1
    groups: dict[tuple, int] = {}
    for q in np.flatnonzero(np.isin(cand, cand[bad])).tolist():
        lo, hi = state_start[q], state_start[q] + n_pairs[q]
        sig = (int(cand[q]), int(block[q]), tuple(p_blk[lo:hi].tolist()),
               tuple(p_key[lo:hi].tolist()))
        got = groups.get(sig)
        if got is None:
            got = groups[sig] = next_id
            next_id += 1
        out[q] = got
    return dense(out)
