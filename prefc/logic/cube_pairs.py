"""Products of two DFAs over disjoint atoms with one row per pair of edges.

Over disjoint atoms the guard of a product edge is the conjunction of two edges' guards,
and everything minimisation needs of it factorises: its hash weight is the product of the
two edges' (each the sum of its cubes', over its own atoms), its least letter the union of
theirs, its identity the pair of theirs. So the product keeps one row per pair of edges
where cube rows would keep one per pair of cubes: on the random conjunctions of
bench_ltlf.py (guards of 1.6 and 2.2 cubes on average) 4 million rows instead of 13. The
cubes of a row are made only where a consumer asks (``PairEdges.expanded``), and its BDD
guard from the two edges' BDDs (``PairEdges.materialise``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from itertools import pairwise

import numpy as np

from prefc.logic.cube_partition import (
    PRIMES,
    Quotient,
    Rows,
    cube_weights,
    literal_weights,
    minimal,
)
from prefc.logic.cubes import (
    MAX_PAIRS,
    CubeEdges,
    Side,
    grouped_rows,
    layered_product,
    remapped,
    row_edges,
)
from prefc.logic.guards import Guard, GuardSpace
from prefc.logic.partition import ranges


class EdgeTable:
    """The edges of one DFA over the product's atoms (rows of one edge adjacent): per state
    a range of edges; per edge its target, its rows, hash weights over the DFA's atoms,
    least letter and a guard identity. With ``with_true``, one more edge of no state: true,
    target -1."""

    def __init__(self, c: CubeEdges, onto: Sequence[str], xy: list, with_true: bool) -> None:
        pos, neg = remapped(c.pos, c.atoms, onto), remapped(c.neg, c.atoms, onto)
        n_atoms = len(onto)
        bit = {a: 1 << (n_atoms - 1 - i) for i, a in enumerate(onto)}
        scope = sum(bit[a] for a in c.atoms)
        if with_true:
            pos, neg = np.r_[pos, 0], np.r_[neg, 0]
        code = np.r_[c.src * c.n + c.tgt, -1] if with_true else c.src * c.n + c.tgt
        head = np.r_[True, code[1:] != code[:-1]]
        self.row_start = np.flatnonzero(head)
        self.row_count = np.diff(np.r_[self.row_start, len(code)])
        self.n_edges = len(self.row_start)
        self.tgt = np.r_[c.tgt, -1][self.row_start] if with_true else c.tgt[self.row_start]
        e_src = c.src[self.row_start[:len(self.row_start) - with_true]]
        self.start = np.searchsorted(e_src, np.arange(c.n))
        self.count = np.diff(np.r_[self.start, len(e_src)])
        self.pos, self.neg = pos, neg
        w = cube_weights(pos, neg, n_atoms, xy, scope)
        self.weights = [np.add.reduceat(wi, self.row_start) % p for wi, p in zip(w, PRIMES,
                                                                              strict=True)]
        size = np.bitwise_count(pos).astype(np.int64)
        self.size = np.minimum.reduceat(size, self.row_start)
        least = size == np.repeat(self.size, self.row_count)
        self.mask = np.maximum.reduceat(np.where(least, pos, -1), self.row_start)
        ids: dict[tuple, int] = {}
        bounds = np.r_[self.row_start, len(code)].tolist()
        p_l, n_l = pos.tolist(), neg.tolist()
        self.gid = np.fromiter(
            (ids.setdefault((tuple(p_l[lo:hi]), tuple(n_l[lo:hi])), len(ids))
             for lo, hi in pairwise(bounds)),
            np.int64, self.n_edges)


@dataclass(frozen=True, eq=False)
class PairEdges:
    """Edges whose guards are rows ``(ea, eb)``: edge ``ea`` of A and ``eb`` of B conjoined
    (``src`` non-decreasing, the rows of one edge adjacent); ``a_edges``/``b_edges``: the
    two DFAs' edges, for the BDD guards."""

    n: int
    atoms: tuple[str, ...]
    src: np.ndarray
    tgt: np.ndarray
    ea: np.ndarray
    eb: np.ndarray
    A: EdgeTable
    B: EdgeTable
    a_edges: Sequence
    b_edges: Sequence

    def n_edges(self) -> int:
        return row_edges(self.n, self.src, self.tgt)

    @cached_property
    def expanded(self) -> CubeEdges:
        """The same edges as cube rows."""
        pos, neg, of = expand(self.A, self.B, self.ea, self.eb)
        return CubeEdges(self.n, self.atoms, self.src[of], self.tgt[of], pos, neg)

    def materialise(self, space: GuardSpace) -> list[tuple[tuple[int, Guard], ...]]:
        """Per state, ``(target, guard)``: each row the conjunction of its two guards."""
        ga = [g for e in self.a_edges for _, g in e] + [space.true]
        gb = [g for e in self.b_edges for _, g in e] + [space.true]
        guards = (ga[i] & gb[j] for i, j in zip(self.ea.tolist(), self.eb.tolist(),
                                                strict=True))
        return grouped_rows(self.n, self.src, self.tgt, guards)


def expand(A: EdgeTable, B: EdgeTable, ea: np.ndarray, eb: np.ndarray
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The cubes of rows ``(ea, eb)``: pos, neg and the row each comes from."""
    ra, o1 = ranges(A.row_start[ea], A.row_count[ea])
    rb, o2 = ranges(B.row_start[eb[o1]], B.row_count[eb[o1]])
    ra = ra[o2]
    return A.pos[ra] | B.pos[rb], A.neg[ra] | B.neg[rb], o1[o2]


@dataclass
class PairProduct:
    """A reachable product: component states per product state, its rows (by source) as
    pairs of edges of the two DFAs' tables."""

    comps: np.ndarray
    src: np.ndarray
    tgt: np.ndarray
    ea: np.ndarray
    eb: np.ndarray
    A: EdgeTable
    B: EdgeTable


def pair_product(a: CubeEdges, b: CubeEdges, a_initial: int, b_initial: int,
                 stop_a: frozenset[int], stop_b: frozenset[int], atoms: Sequence[str]
                 ) -> PairProduct | None:
    """As ``prefc.logic.cubes.product`` (atoms disjoint), one row per pair of edges; an
    edge of ``a`` into the sink pairs with B's true edge."""
    na, nb = a.n, b.n
    if na * nb > MAX_PAIRS:
        return None
    xy = literal_weights(len(atoms))
    A, B = EdgeTable(a, atoms, xy, True), EdgeTable(b, atoms, xy, True)
    true_edge = B.n_edges - 1
    a_stop = np.zeros(na, dtype=bool)
    a_stop[list(stop_a)] = True
    b_stop = np.zeros(nb + 1, dtype=bool)  # the last: the true edge's target, -1
    b_stop[[*stop_b, nb]] = True
    comps, sink, (src, tgt, ea, eb) = layered_product(
        Side(A.start, A.count, A.tgt, a_stop), Side(B.start, B.count, B.tgt, b_stop),
        true_edge, a_initial * nb + b_initial, _all_pairs, _pair_edges,
        lambda sunk_a, b_count: _live_pairs(sunk_a, b_count, len(stop_b)))
    if sink >= 0:  # the sink: a deciding component state with the other's initial
        first = (min(stop_a), b_initial) if stop_a else (a_initial, min(stop_b))
        comps = np.insert(comps, sink, first, axis=0)
        at = int(np.searchsorted(src, sink))
        loop = _true_pair(A, B)  # true & true
        src, tgt = np.insert(src, at, sink), np.insert(tgt, at, sink)
        ea, eb = np.insert(ea, at, loop[0]), np.insert(eb, at, loop[1])
    return PairProduct(comps, src, tgt, ea, eb, A, B)


def _all_pairs(ea: np.ndarray, eb: np.ndarray) -> tuple[None, tuple[np.ndarray, ...]]:
    """Every pair of edges is a row (the atoms are disjoint), its payload the pair."""
    return None, (ea, eb)


def _pair_edges(ea: np.ndarray, eb: np.ndarray) -> int:
    """Each pair of edges is an edge."""
    return len(ea)


def _live_pairs(sunk_a: np.ndarray, b_count: np.ndarray, n_stop_b: int) -> int:
    """At least this many edges: each pair of an edge of ``a`` into no stop state and an
    edge of ``b`` into none is an edge of its own (one edge per target in either DFA)."""
    return int(np.where(sunk_a, 0, np.maximum(b_count - n_stop_b, 0)).sum())


def _true_pair(A: EdgeTable, B: EdgeTable) -> tuple[int, int]:
    """The two true edges: their conjunction is true."""
    return A.n_edges - 1, B.n_edges - 1


def pair_rows(A: EdgeTable, B: EdgeTable, ea: np.ndarray, eb: np.ndarray, n_atoms: int
              ) -> Rows:
    """Pair rows as ``prefc.logic.cube_partition`` minimises them."""
    weights = [(wa[ea] * wb[eb]) % p for wa, wb, p in zip(A.weights, B.weights, PRIMES,
                                                          strict=True)]
    bits = max(int(A.gid.max()).bit_length(), int(B.gid.max()).bit_length(), 1)
    return Rows(weights, (A.gid[ea], B.gid[eb]), bits, A.size[ea] + B.size[eb],
                A.mask[ea] | B.mask[eb], n_atoms,
                lambda idx: expand(A, B, ea[idx], eb[idx]))


def minimal_pairs(n: int, p: PairProduct, src: np.ndarray, tgt: np.ndarray, ea: np.ndarray,
                  eb: np.ndarray, output: np.ndarray, initial: int, atoms: tuple[str, ...],
                  canonical: bool, a_edges: Sequence, b_edges: Sequence
                  ) -> tuple[PairEdges, np.ndarray]:
    """The minimal quotient of pair rows, and one original state per new state."""
    q: Quotient = minimal(n, src, tgt, pair_rows(p.A, p.B, ea, eb, len(atoms)), output,
                          initial, canonical)
    return (PairEdges(q.n, atoms, q.src, q.tgt, ea[q.rows], eb[q.rows], p.A, p.B, a_edges,
                      b_edges), q.reps)
