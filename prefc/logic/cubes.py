"""Guards as cube rows: the compact edge form of large products over at most 62 atoms.

Measured on GFand(n) (``G p1 & F p2 & … & F pn``, 3ⁿ⁻¹ guarded edges), a BDD object per
guarded edge costs ≈7 µs and ~300 bytes of Python: 14.3 million edges at n=16 do not fit a
minute or 12 GB. Here an edge is a few rows of one array instead: a row is a cube, a pair
of int64 masks (atoms true, atoms false; the i-th of the sorted atoms is bit ``n-1-i``, so
the least letter of a cube is its positive mask and compares as ``GuardSpace.letter_key``
does), and the rows of one ``(source, target)`` are a disjoint DNF of its guard. The
product of two rows is two ORs and an emptiness test (``pos & neg == 0``), vectorised over
a BFS layer; the product of complete disjoint guards stays complete and disjoint.

Minimisation hashes the function letter → block of each state: the sum over its rows of
``r(block) · Π_pos x_i · Π_neg y_i · Π_free (x_i + y_i)`` modulo two primes near 2³² (the
cube's letter-weight sum factorises, so a row costs one table look-up per byte of its
masks); equal functions have equal hashes, so rounds of regrouping by hash only ever merge
too much. The final partition is then checked exactly, state by state against its block's
first member (equal sorted rows, or else every pair of meeting rows into one block: the two
DNFs cover every letter once each); the states of a block that fail become one new block
(a true distinction, so the partition stays coarser than the minimal one) and the rounds
resume. BDD guards (``CubeEdges.materialise``) are built only when a consumer asks.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from prefc.logic.budget import current_limits
from prefc.logic.guards import Guard, GuardSpace
from prefc.logic.partition import runs

MAX_ATOMS = 62  # atoms a cube mask holds (int64, sign bit unused)
MAX_PAIRS = 1 << 26  # state pairs beyond which the dense pair index is not used
_PRIMES = np.array([4294967291, 4294967279], dtype=np.uint64)
_RNG = np.random.default_rng(20261216)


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
        """Distinct (source, target) pairs."""
        code = self.src * self.n + self.tgt
        return int(np.count_nonzero(np.r_[True, code[1:] != code[:-1]])) if len(code) else 0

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

        out: list[list[tuple[int, Guard]]] = [[] for _ in range(self.n)]
        last = (-1, -1)
        for s, t, p, q in zip(self.src.tolist(), self.tgt.tolist(), self.pos.tolist(),
                              self.neg.tolist(), strict=True):
            g = cube(p, q)
            row = out[s]
            if (s, t) == last:
                row[-1] = (t, row[-1][1] | g)
            else:
                row.append((t, g))
                last = (s, t)
        return [tuple(r) for r in out]

    def sinks(self, accepting: np.ndarray, value: bool) -> frozenset[int]:
        """States whose every row loops, with acceptance ``value``."""
        leaves = np.bincount(self.src[self.tgt != self.src], minlength=self.n)
        return frozenset(np.flatnonzero((leaves == 0) & (accepting == value)).tolist())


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


def _first_of_each(codes: np.ndarray, slot: np.ndarray | None) -> np.ndarray:
    """The distinct values of ``codes``, without sorting (``slot``: scratch indexed by
    them, or None to size one)."""
    if not len(codes):
        return codes
    if slot is None:
        return np.unique(codes)
    at = np.arange(len(codes), dtype=np.int64)
    slot[codes] = at  # one write per value survives
    return codes[slot[codes] == at]


class _Csr:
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


def _ranges(start: np.ndarray, count: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    total = int(count.sum())
    owner = np.repeat(np.arange(len(count), dtype=np.int64), count)
    offset = np.arange(total, dtype=np.int64) - np.repeat(np.cumsum(count) - count, count)
    return start[owner] + offset, owner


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
    index = np.full(na * nb, -1, dtype=np.int64)
    slot = np.zeros(na * nb, dtype=np.int64)
    state_slot = np.zeros(na * nb + 1, dtype=np.int64)
    n_pairs = A.n_edges * B.n_edges
    pair_slot = np.zeros(n_pairs, dtype=np.int64) if n_pairs <= MAX_PAIRS else None
    code0 = a_initial * nb + b_initial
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
        ia, own = _ranges(A.start[qa], A.count[qa])
        sunk_a = a_stop[A.tgt[ia]]
        b_start = np.where(sunk_a, true_row, B.start[qb[own]])
        ib, k = _ranges(b_start, np.where(sunk_a, 1, B.count[qb[own]]))
        pa, powner = ia[k], own[k]
        pos = A.pos[pa] | b_pos[ib]
        neg = A.neg[pa] | b_neg[ib]
        if not disjoint:
            live = (pos & neg) == 0
            pa, ib, powner, pos, neg = pa[live], ib[live], powner[live], pos[live], neg[live]
        tb = b_tgt[ib]
        sunk = b_stop[tb]  # the true row's target, -1, is the last entry
        tcode = A.tgt[pa] * nb + tb
        if sink < 0 and sunk.any():
            sink = n_known
            n_known += 1
        stay = ~sunk
        frontier = _first_of_each(tcode[stay], slot)
        frontier = frontier[index[frontier] < 0]
        index[frontier] = np.arange(n_known, n_known + len(frontier))
        n_known += len(frontier)
        codes.append(frontier)
        row_src = fid[powner]
        parts.append((row_src, np.where(sunk, sink, index[tcode]), pos, neg))
        # edges: the pairs of their edges' first rows, or (over shared atoms) the distinct
        # pairs of edges that meet, and one into the sink per state that has one
        if disjoint:
            n_edges += int(np.count_nonzero(A.head[pa[stay]] & b_head[ib[stay]]))
        else:
            pair = A.edge[pa[stay]] * B.n_edges + B.edge[ib[stay]]
            n_edges += len(_first_of_each(pair, pair_slot))
        n_edges += len(_first_of_each(row_src[sunk], state_slot))
    limits.check(n_known, n_edges + (sink >= 0))  # with the sink's loop
    comp_codes = np.concatenate(codes)
    comps = np.stack([comp_codes // nb, comp_codes % nb], axis=1)
    src, tgt, pos, neg = (np.concatenate([p[i] for p in parts]) for i in range(4))
    if sink >= 0:  # the sink: a deciding component state with the other's initial
        first = (min(stop_a), b_initial) if stop_a else (a_initial, min(stop_b))
        comps = np.insert(comps, sink, first, axis=0)
        at = int(np.searchsorted(src, sink))
        src, tgt = np.insert(src, at, sink), np.insert(tgt, at, sink)
        pos, neg = np.insert(pos, at, 0), np.insert(neg, at, 0)
    return CubeProduct(comps, src, tgt, pos, neg)


# --------------------------------------------------------------------------------------------
# Minimisation
# --------------------------------------------------------------------------------------------


def _weight_tables(n_atoms: int) -> list[np.ndarray]:
    """Per prime, per byte of the masks, the table (pos byte · 256 + neg byte) → the
    product of the byte's literal weights (x if true, y if false, x + y if free)."""
    tables = []
    for p in _PRIMES.tolist():
        x = _RNG.integers(1, p, size=n_atoms).astype(object)
        y = _RNG.integers(1, p, size=n_atoms).astype(object)
        per_byte = []
        for lo in range(0, n_atoms, 8):
            bits = list(range(lo, min(lo + 8, n_atoms)))
            idx = np.arange(1 << 16)
            pb, nb = idx >> 8, idx & 255
            t = np.ones(1 << 16, dtype=np.uint64)
            for j, bit in enumerate(bits):
                i = n_atoms - 1 - bit  # the atom of mask bit ``bit``
                on, off = (pb >> j) & 1, (nb >> j) & 1
                f = np.where(on & off, 0, np.where(on, int(x[i]), np.where(
                    off, int(y[i]), int((x[i] + y[i]) % p)))).astype(np.uint64)
                t = (t * f) % np.uint64(p)
            per_byte.append(t)
        tables.append(per_byte)
    return tables


def _row_weights(pos: np.ndarray, neg: np.ndarray, n_atoms: int) -> list[np.ndarray]:
    out = []
    for prime, per_byte in zip(_PRIMES, _weight_tables(n_atoms), strict=True):
        w = np.ones(len(pos), dtype=np.uint64)
        for k, table in enumerate(per_byte):
            code = ((pos >> (8 * k)) & 255) * 256 + ((neg >> (8 * k)) & 255)
            w = (w * table[code]) % prime
        out.append(w)
    return out


def _dense(keys: np.ndarray) -> np.ndarray:
    return np.unique(keys, return_inverse=True)[1].reshape(-1).astype(np.int64)


def _refine(block: np.ndarray, src_start: np.ndarray, tgt: np.ndarray,
            weights: list[np.ndarray]) -> np.ndarray:
    """Rounds of regrouping by the hash of letter → block until no block splits."""
    count = int(block.max()) + 1
    while True:
        hashes = []
        for prime, w in zip(_PRIMES, weights, strict=True):
            r = _RNG.integers(1, int(prime), size=count, dtype=np.uint64)
            val = (r[block[tgt]] * w) % prime
            hashes.append(np.add.reduceat(val, src_start) % prime)
        key = (hashes[0] << np.uint64(32)) | hashes[1]
        new = _dense(block * (1 << 40) + _dense(key))  # < 2^23 blocks, < 2^40 hashes
        new_count = int(new.max()) + 1
        if new_count == count:
            return block
        block, count = new, new_count


def _same_function(rows_a: tuple[np.ndarray, ...], rows_b: tuple[np.ndarray, ...]) -> bool:
    """Exact: two complete disjoint DNFs (block, pos, neg) give every letter one block."""
    blk_a, pos_a, neg_a = rows_a
    blk_b, pos_b, neg_b = rows_b
    step = max(1, (1 << 22) // max(1, len(blk_b)))
    for lo in range(0, len(blk_a), step):
        sl = slice(lo, lo + step)
        meet = (((pos_a[sl, None] & neg_b[None, :]) == 0)
                & ((neg_a[sl, None] & pos_b[None, :]) == 0))
        if (meet & (blk_a[sl, None] != blk_b[None, :])).any():
            return False
    return True


def _sorted_rows(owner: np.ndarray, blk: np.ndarray, pos: np.ndarray, neg: np.ndarray,
                 n_owners: int, n_blocks: int, n_atoms: int) -> np.ndarray:
    """The order of rows by (owner, block, pos, neg): one packed key where it fits."""
    lits = pos << n_atoms | neg if 2 * n_atoms <= 62 else None
    if lits is not None:
        width = 2 * n_atoms
        if n_owners.bit_length() + n_blocks.bit_length() + width <= 62:
            return np.argsort((owner * n_blocks + blk) << width | lits)
        return np.lexsort((lits, owner * n_blocks + blk))
    return np.lexsort((neg, pos, blk, owner))


def _unconfirmed(block: np.ndarray, src: np.ndarray, tgt: np.ndarray, pos: np.ndarray,
                 neg: np.ndarray, src_start: np.ndarray, n_atoms: int) -> np.ndarray:
    """States whose function letter → block differs from their block's first member's."""
    n = len(block)
    _, first = np.unique(block, return_index=True)
    rep = first[block]
    multi = rep != np.arange(n)
    if not multi.any():
        return np.zeros(0, dtype=np.int64)
    count = np.diff(np.r_[src_start, len(src)])
    bad = np.flatnonzero(multi & (count != count[rep])).tolist()
    cand = np.flatnonzero(multi & (count == count[rep]))
    blk = block[tgt]
    if len(cand):  # the rows of the candidates and their reps, each state's sorted
        states = np.unique(np.r_[cand, rep[cand]])
        at, owner = _ranges(src_start[states], count[states])
        o = _sorted_rows(owner, blk[at], pos[at], neg[at], len(states), n, n_atoms)
        s_at = at[o]  # sorted rows, in the states' ranges: position of a state's k-th row
        where = np.full(n, -1, dtype=np.int64)
        where[states] = np.r_[0, np.cumsum(count[states])[:-1]]
        c_at, c_owner = _ranges(where[cand], count[cand])
        r_at = where[rep[cand]][c_owner] + (c_at - where[cand][c_owner])
        mine, theirs = s_at[c_at], s_at[r_at]
        differs = ((blk[mine] != blk[theirs]) | (pos[mine] != pos[theirs])
                   | (neg[mine] != neg[theirs]))
        bad += np.unique(cand[c_owner[differs]]).tolist()
    wrong = []
    for s in bad:
        r = int(rep[s])
        lo_s, hi_s, lo_r, hi_r = src_start[s], src_start[s] + count[s], src_start[r], \
            src_start[r] + count[r]
        if not _same_function((blk[lo_s:hi_s], pos[lo_s:hi_s], neg[lo_s:hi_s]),
                              (blk[lo_r:hi_r], pos[lo_r:hi_r], neg[lo_r:hi_r])):
            wrong.append(s)
    return np.asarray(wrong, dtype=np.int64)


def minimal(n: int, src: np.ndarray, tgt: np.ndarray, pos: np.ndarray, neg: np.ndarray,
            output: np.ndarray, initial: int, atoms: tuple[str, ...], canonical: bool
            ) -> tuple[CubeEdges, np.ndarray]:
    """Minimise (Moore, on ``output``; rows by source) and number the quotient in BFS
    order, canonically if asked (a state's targets by their least letters); returns the
    quotient and one original state per new state."""
    src_start = np.searchsorted(src, np.arange(n))
    weights = _row_weights(pos, neg, len(atoms))
    block = _dense(np.asarray(output))
    while True:
        block = _refine(block, src_start, tgt, weights)
        wrong = _unconfirmed(block, src, tgt, pos, neg, src_start, len(atoms))
        if not len(wrong):
            break
        # a hash collision: in each block, the states unlike its first member become one
        # new block (a true distinction: the partition stays coarser than the minimal
        # one), and the rounds go on
        block = block.copy()
        block[wrong] = block.max() + 1 + _dense(block[wrong])
    return _quotient(block, src, tgt, pos, neg, initial, atoms, canonical)


def _quotient(block: np.ndarray, src: np.ndarray, tgt: np.ndarray, pos: np.ndarray,
              neg: np.ndarray, initial: int, atoms: tuple[str, ...], canonical: bool
              ) -> tuple[CubeEdges, np.ndarray]:
    n_blocks = int(block.max()) + 1
    present, first = np.unique(block, return_index=True)
    rep = np.zeros(n_blocks, dtype=np.int64)
    rep[present] = first
    if n_blocks == len(block):
        r_src, r_tgt, r_pos, r_neg = block[src], block[tgt], pos, neg
    else:
        e = np.flatnonzero(rep[block[src]] == src)  # the rows of the representatives
        r_src, r_tgt, r_pos, r_neg = block[src[e]], block[tgt[e]], pos[e], neg[e]
    code = r_src * n_blocks + r_tgt
    by = np.argsort(code)  # rows by edge (in any order within one)
    code, r_src, r_tgt, r_pos, r_neg = code[by], r_src[by], r_tgt[by], r_pos[by], r_neg[by]
    heads, ends = runs(code)
    m_src, m_tgt = r_src[heads], r_tgt[heads]
    if canonical:  # an edge's least letter: its rows' least (fewest atoms, larger mask)
        size = np.bitwise_count(r_pos).astype(np.int64)
        if len(heads) == len(code):  # one row per edge
            m_size, m_mask = size, r_pos
        else:
            m_size = np.minimum.reduceat(size, heads)
            least = size == np.repeat(m_size, ends - heads)
            m_mask = np.maximum.reduceat(np.where(least, r_pos, -1), heads)
        width = len(atoms)
        if n_blocks.bit_length() + 6 + width <= 62:  # one packed key
            edge_order = np.argsort(((m_src * 64 + m_size) << width) + ((1 << width) - 1
                                                                         - m_mask))
        else:
            edge_order = np.lexsort((-m_mask, m_src * 64 + m_size))
    else:
        edge_order = np.argsort(m_src, kind="stable")
    m_src, m_tgt = m_src[edge_order], m_tgt[edge_order]
    e_head, e_len = heads[edge_order], (ends - heads)[edge_order]
    edge_start = np.searchsorted(m_src, np.arange(n_blocks + 1))
    new_id = np.full(n_blocks, -1, dtype=np.int64)
    root = int(block[initial])
    new_id[root] = 0
    order = [np.array([root], dtype=np.int64)]
    frontier, count = order[0], 1
    while len(frontier):
        idx, _ = _ranges(edge_start[frontier], edge_start[frontier + 1] - edge_start[frontier])
        seen = m_tgt[idx]
        fresh = seen[new_id[seen] < 0]
        if not len(fresh):
            break
        uniq, first_at = np.unique(fresh, return_index=True)
        frontier = uniq[np.argsort(first_at, kind="stable")]
        new_id[frontier] = np.arange(count, count + len(frontier))
        count += len(frontier)
        order.append(frontier)
    blocks_in_order = np.concatenate(order)
    edges_at, _ = _ranges(edge_start[blocks_in_order],
                          edge_start[blocks_in_order + 1] - edge_start[blocks_in_order])
    if len(heads) == len(code):
        rows_at, row_edge = e_head[edges_at], np.arange(len(edges_at))
    else:
        rows_at, row_edge = _ranges(e_head[edges_at], e_len[edges_at])
    out = CubeEdges(len(blocks_in_order), atoms, new_id[m_src[edges_at]][row_edge],
                    new_id[r_tgt[rows_at]], r_pos[rows_at], r_neg[rows_at])
    return out, rep[blocks_in_order]


class LazyEdges(Sequence):
    """The per-state ``(target, guard)`` tuples of cube rows, built on first access."""

    def __init__(self, cubes: CubeEdges, space: GuardSpace) -> None:
        self.cubes = cubes
        self.space = space
        self._built: list[Any] | None = None
        self._n_edges: int | None = None

    def __len__(self) -> int:
        return self.cubes.n

    def __getitem__(self, i: Any) -> Any:
        if self._built is None:
            self._built = self.cubes.materialise(self.space)
        return self._built[i]

    def __iter__(self) -> Any:
        if self._built is None:
            self._built = self.cubes.materialise(self.space)
        return iter(self._built)

    @property
    def n_edges(self) -> int:
        if self._n_edges is None:
            self._n_edges = self.cubes.n_edges()
        return self._n_edges
