"""Guards as cube rows: the compact edge form of large products over at most 62 atoms.

Measured on GFand(n) (``G p1 & F p2 & … & F pn``, 3ⁿ⁻¹ guarded edges), a BDD object per
guarded edge costs ≈7 µs and ~300 bytes of Python: 14.3 million edges at n=16 do not fit a
minute or 12 GB. Here an edge is a few rows of one array instead: a row is a cube, a pair
of int64 masks (atoms true, atoms false; the i-th of the sorted atoms is bit ``n-1-i``, so
the least letter of a cube is its positive mask and compares as ``GuardSpace.letter_key``
does), and the rows of one ``(source, target)`` are a disjoint DNF of its guard. The
product of two rows is two ORs and an emptiness test (``pos & neg == 0``), vectorised over
a BFS layer; the product of complete disjoint guards stays complete and disjoint. Over
disjoint atoms ``prefc.logic.cube_pairs`` keeps one row per pair of edges instead; both
are minimised by ``prefc.logic.cube_partition`` (hashing, every merge confirmed exactly).

Rows serve the narrow products, whose states have few targets each (counter, nim); wide
ones, whose targets multiply, run on shared diagrams instead (``prefc.logic.diagrams``:
GFand n=16 in 0.2 s there, 15 s on pairs of edges, same run). BDD guards (``LazyEdges``)
are built only when a consumer reads the edges.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from prefc.logic.budget import current_limits
from prefc.logic.cube_partition import Rows, cube_weights, distinct, literal_weights
from prefc.logic.cube_partition import minimal as minimal_rows
from prefc.logic.guards import Guard, GuardSpace
from prefc.logic.partition import ranges

MAX_ATOMS = 62  # atoms a cube mask holds (int64, sign bit unused)
MAX_PAIRS = 1 << 26  # state pairs beyond which the dense pair index is not used


@dataclass(frozen=True, eq=False)
class CubeEdges:
    """Guarded edges as rows (``src`` non-decreasing; the rows of one edge adjacent)."""

    n: int
    atoms: tuple[str, ...]
    src: np.ndarray
    tgt: np.ndarray
    pos: np.ndarray
    neg: np.ndarray

    @property
    def row_start(self) -> np.ndarray:
        return np.searchsorted(self.src, np.arange(self.n + 1))

    def n_edges(self) -> int:
        return row_edges(self.n, self.src, self.tgt)

    def materialise(self, space: GuardSpace) -> list[tuple[tuple[int, Guard], ...]]:
        """Per state, ``(target, guard)`` in row order, guards as BDDs of ``space``."""
        nbits = len(self.atoms)
        lits = [(space.var(a), ~space.var(a)) for a in self.atoms]
        memo: dict[tuple[int, int], Guard] = {}

        def cube(p: int, q: int) -> Guard:
            g = memo.get((p, q))
            if g is None:
                g = space.true
                for i in range(nbits):
                    bit = 1 << (nbits - 1 - i)
                    if p & bit:
                        g = g & lits[i][0]
                    elif q & bit:
                        g = g & lits[i][1]
                memo[(p, q)] = g
            return g

        guards = map(cube, self.pos.tolist(), self.neg.tolist())
        return grouped_rows(self.n, self.src, self.tgt, guards)


def row_edges(n: int, src: np.ndarray, tgt: np.ndarray) -> int:
    """Distinct (source, target) pairs of rows by source, the rows of one edge adjacent."""
    code = src * n + tgt
    return int(np.count_nonzero(np.r_[True, code[1:] != code[:-1]])) if len(code) else 0


def grouped_rows(n: int, src: np.ndarray, tgt: np.ndarray, guards: Iterable[Guard]
                 ) -> list[tuple[tuple[int, Guard], ...]]:
    """Per state, ``(target, guard)`` from rows by source: the guards of adjacent rows with
    one source and target are joined."""
    out: list[list[tuple[int, Guard]]] = [[] for _ in range(n)]
    last = (-1, -1)
    for s, t, g in zip(src.tolist(), tgt.tolist(), guards, strict=True):
        row = out[s]
        if (s, t) == last:
            row[-1] = (t, row[-1][1] | g)
        else:
            row.append((t, g))
            last = (s, t)
    return [tuple(r) for r in out]


def from_guards(edges: Sequence[Sequence[tuple[int, Guard]]], atoms: Sequence[str],
                space: GuardSpace) -> CubeEdges | None:
    """The rows of BDD-guarded edges (their paths to true), None over too many atoms."""
    atoms = tuple(sorted(atoms))
    if len(atoms) > MAX_ATOMS:
        return None
    bit = {a: 1 << (len(atoms) - 1 - i) for i, a in enumerate(atoms)}
    memo: dict[int, list[tuple[int, int]]] = {}
    src, tgt, pos, neg = [], [], [], []
    for q, row in enumerate(edges):
        for t, g in row:
            got = memo.get(int(g))
            if got is None:
                got = []
                for c in space.cubes(g):
                    p = sum(bit[a] for a, v in c.items() if v)
                    got.append((p, sum(bit[a] for a, v in c.items() if not v)))
                memo[int(g)] = got
            for p, m in got:
                src.append(q)
                tgt.append(t)
                pos.append(p)
                neg.append(m)
    arr = [np.asarray(x, dtype=np.int64) for x in (src, tgt, pos, neg)]
    return CubeEdges(len(edges), atoms, *arr)


def cube_count(edges: Sequence[Sequence[tuple[int, Guard]]], space: GuardSpace) -> int:
    """How many rows ``from_guards`` would make (paths to true, counted per BDD node)."""
    memo: dict[int, int] = {int(space.true): 1, int(space.false): 0}

    def paths(g: Guard) -> int:
        k = int(g)
        got = memo.get(k)
        if got is None:
            _, low, high = space.branches(g)
            got = memo[k] = paths(low) + paths(high)
        return got

    return sum(paths(g) for row in edges for _, g in row)


def remapped(masks: np.ndarray, atoms: Sequence[str], onto: Sequence[str]) -> np.ndarray:
    """Masks over ``atoms`` as masks over the superset ``onto`` (both sorted)."""
    if tuple(atoms) == tuple(onto):
        return masks
    at = {a: i for i, a in enumerate(onto)}
    out = np.zeros_like(masks)
    n, m = len(atoms), len(onto)
    for i, a in enumerate(atoms):
        out |= ((masks >> (n - 1 - i)) & 1) << (m - 1 - at[a])
    return out


def first_of_each(codes: np.ndarray, slot: np.ndarray | None) -> np.ndarray:
    """The distinct values of ``codes``, without sorting (``slot``: scratch indexed by
    them, or None to size one)."""
    if not len(codes):
        return codes
    if slot is None:
        return distinct(codes)
    at = np.arange(len(codes), dtype=np.int64)
    slot[codes] = at  # one write per value survives
    return codes[slot[codes] == at]


class _Csr:
    """One DFA's rows over the product's atoms, by state, with the edge of each row."""

    def __init__(self, c: CubeEdges, onto: Sequence[str]) -> None:
        self.start = c.row_start[:-1]
        self.count = np.diff(c.row_start)
        self.tgt = c.tgt
        code = c.src * c.n + c.tgt  # the first row of each edge
        self.head = np.r_[True, code[1:] != code[:-1]] if len(code) else code.astype(bool)
        self.edge = np.cumsum(self.head) - 1  # the edge of each row
        self.n_edges = int(self.head.sum())
        self.pos = remapped(c.pos, c.atoms, onto)
        self.neg = remapped(c.neg, c.atoms, onto)


@dataclass(frozen=True)
class Side:
    """One DFA as the layered product reads it: state ``q``'s rows ``start[q] ..
    start[q] + count[q]``, each row's target and which states stop (deciding states)."""

    start: np.ndarray
    count: np.ndarray
    tgt: np.ndarray
    stop: np.ndarray


RowFilter = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray | None, tuple[np.ndarray, ...]]]


def layered_product(a: Side, b: Side, true_b: int, code0: int, rows: RowFilter,
                    count_edges: Callable[[np.ndarray, np.ndarray], int],
                    edge_floor: Callable[[np.ndarray, np.ndarray], int] | None = None
                    ) -> tuple[np.ndarray, int, list[np.ndarray]]:
    """The reachable synchronous product of two DFAs, a BFS layer at a time, from pair
    code ``code0`` (``qa * nb + qb``); pairs with a stopping component are one sink, and a
    row of ``a`` into a stopping state pairs with row ``true_b`` of ``b`` only. ``rows``
    gives the rows ``(pa, ib)`` that are live (None: all) and their payload columns;
    ``count_edges`` the edges among live rows not into the sink (for the limits), and
    ``edge_floor`` (if given) a lower bound on them from each row of ``a``'s stop flag and
    its state's count of ``b`` rows, held to the limits before the layer's pairs are built.
    Returns
    the component states per product state (the sink not included), the sink's number
    (-1: none) and the columns ``src, tgt, *payload`` (by source)."""
    nb = len(b.stop) - 1
    n_codes = len(a.stop) * nb
    index = np.full(n_codes, -1, dtype=np.int64)
    slot = np.zeros(n_codes, dtype=np.int64)
    state_slot = np.zeros(n_codes + 1, dtype=np.int64)
    index[code0] = 0
    codes = [np.array([code0], dtype=np.int64)]
    n_known, n_edges, sink = 1, 0, -1
    frontier = codes[0]
    parts: list[tuple[np.ndarray, ...]] = []
    limits = current_limits()
    while len(frontier):
        limits.check(n_known, n_edges)
        fid = index[frontier]
        qa, qb = frontier // nb, frontier % nb
        ia, own = ranges(a.start[qa], a.count[qa])
        sunk_a = a.stop[a.tgt[ia]]
        b_count = b.count[qb[own]]
        if edge_floor is not None:
            limits.check(n_known, n_edges + edge_floor(sunk_a, b_count))
        b_start = np.where(sunk_a, true_b, b.start[qb[own]])
        ib, k = ranges(b_start, np.where(sunk_a, 1, b_count))
        pa, powner = ia[k], own[k]
        live, payload = rows(pa, ib)
        if live is not None:
            pa, ib, powner = pa[live], ib[live], powner[live]
            payload = tuple(p[live] for p in payload)
        tb = b.tgt[ib]
        sunk = b.stop[tb]  # the true row's target, -1, is the last entry
        tcode = a.tgt[pa] * nb + tb
        if sink < 0 and sunk.any():
            sink = n_known
            n_known += 1
        stay = ~sunk
        frontier = first_of_each(tcode[stay], slot)
        frontier = frontier[index[frontier] < 0]
        index[frontier] = np.arange(n_known, n_known + len(frontier))
        n_known += len(frontier)
        codes.append(frontier)
        row_src = fid[powner]
        parts.append((row_src, np.where(sunk, sink, index[tcode]), *payload))
        # edges: those of live rows, and one into the sink per state that has one
        n_edges += count_edges(pa[stay], ib[stay])
        n_edges += len(first_of_each(row_src[sunk], state_slot))
    limits.check(n_known, n_edges + (sink >= 0))  # with the sink's loop
    comp_codes = np.concatenate(codes)
    comps = np.stack([comp_codes // nb, comp_codes % nb], axis=1)
    return comps, sink, [np.concatenate(col) for col in zip(*parts, strict=True)]


@dataclass
class CubeProduct:
    """A reachable product: component states per product state and its rows (by source)."""

    comps: np.ndarray
    src: np.ndarray
    tgt: np.ndarray
    pos: np.ndarray
    neg: np.ndarray


def product(a: CubeEdges, b: CubeEdges, a_initial: int, b_initial: int,
            stop_a: frozenset[int], stop_b: frozenset[int], atoms: Sequence[str]
            ) -> CubeProduct | None:
    """The reachable synchronous product, a BFS layer at a time; states with a component in
    ``stop_a``/``stop_b`` are one sink (see ``product_reach_symbolic``). None where the
    dense pair index would be too large. The rows come out by source: a layer's states
    are numbered in order, and a row of ``a`` into the sink pairs with one true row."""
    na, nb = a.n, b.n
    if na * nb > MAX_PAIRS:
        return None
    A, B = _Csr(a, atoms), _Csr(b, atoms)
    true_row = len(B.tgt)  # the one row an a-row into the sink pairs with
    b_tgt = np.r_[B.tgt, -1]
    b_pos, b_neg, b_head = np.r_[B.pos, 0], np.r_[B.neg, 0], np.r_[B.head, True]
    disjoint = not set(a.atoms) & set(b.atoms)
    a_stop = np.zeros(na, dtype=bool)
    a_stop[list(stop_a)] = True
    b_stop = np.zeros(nb + 1, dtype=bool)  # the last: the true row's
    b_stop[[*stop_b, nb]] = True
    n_pairs = A.n_edges * B.n_edges
    pair_slot = np.zeros(n_pairs, dtype=np.int64) if n_pairs <= MAX_PAIRS else None

    def rows(pa: np.ndarray, ib: np.ndarray
             ) -> tuple[np.ndarray | None, tuple[np.ndarray, ...]]:
        pos, neg = A.pos[pa] | b_pos[ib], A.neg[pa] | b_neg[ib]
        return (None if disjoint else (pos & neg) == 0), (pos, neg)

    def count_edges(pa: np.ndarray, ib: np.ndarray) -> int:
        # the pairs of their edges' first rows, or (over shared atoms) the distinct pairs
        # of edges that meet
        if disjoint:
            return int(np.count_nonzero(A.head[pa] & b_head[ib]))
        return len(first_of_each(A.edge[pa] * B.n_edges + B.edge[ib], pair_slot))

    comps, sink, (src, tgt, pos, neg) = layered_product(
        Side(A.start, A.count, A.tgt, a_stop), Side(B.start, B.count, b_tgt, b_stop),
        true_row, a_initial * nb + b_initial, rows, count_edges)
    if sink >= 0:  # the sink: a deciding component state with the other's initial
        first = (min(stop_a), b_initial) if stop_a else (a_initial, min(stop_b))
        comps = np.insert(comps, sink, first, axis=0)
        at = int(np.searchsorted(src, sink))
        src, tgt = np.insert(src, at, sink), np.insert(tgt, at, sink)
        pos, neg = np.insert(pos, at, 0), np.insert(neg, at, 0)
    return CubeProduct(comps, src, tgt, pos, neg)


def cube_rows(pos: np.ndarray, neg: np.ndarray, n_atoms: int) -> Rows:
    """Cube rows as ``prefc.logic.cube_partition`` minimises them."""
    return Rows(cube_weights(pos, neg, n_atoms, literal_weights(n_atoms)), (pos, neg),
                n_atoms, np.bitwise_count(pos).astype(np.int64), pos, n_atoms,
                lambda idx: (pos[idx], neg[idx], np.arange(len(idx))))


def minimal(n: int, src: np.ndarray, tgt: np.ndarray, pos: np.ndarray, neg: np.ndarray,
            output: np.ndarray, initial: int, atoms: tuple[str, ...], canonical: bool
            ) -> tuple[CubeEdges, np.ndarray]:
    """The minimal quotient of cube rows (``prefc.logic.cube_partition.minimal``) and one
    original state per new state."""
    q = minimal_rows(n, src, tgt, cube_rows(pos, neg, len(atoms)), output, initial,
                     canonical)
    return CubeEdges(q.n, atoms, q.src, q.tgt, pos[q.rows], neg[q.rows]), q.reps


class LazyEdges(Sequence):
    """The per-state ``(target, guard)`` tuples of compact edges (``CubeEdges``, or pair
    rows of ``prefc.logic.cube_pairs``), built on first access."""

    def __init__(self, source: Any, space: GuardSpace) -> None:
        self.source = source
        self.space = space
        self._built: list[Any] | None = None
        self._n_edges: int | None = None

    @property
    def cubes(self) -> CubeEdges:
        """The edges as cube rows."""
        return self.source if isinstance(self.source, CubeEdges) else self.source.expanded

    def sinks(self, accepting: np.ndarray, value: bool) -> frozenset[int]:
        """States whose every edge loops, with acceptance ``value``."""
        s = self.source
        leaves = np.bincount(s.src[s.tgt != s.src], minlength=s.n)
        return frozenset(np.flatnonzero((leaves == 0) & (accepting == value)).tolist())

    def __len__(self) -> int:
        return self.source.n

    def __getitem__(self, i: Any) -> Any:
        if self._built is None:
            self._built = self.source.materialise(self.space)
        return self._built[i]

    def __iter__(self) -> Any:
        if self._built is None:
            self._built = self.source.materialise(self.space)
        return iter(self._built)

    @property
    def n_edges(self) -> int:
        if self._n_edges is None:
            self._n_edges = self.source.n_edges()
        return self._n_edges
