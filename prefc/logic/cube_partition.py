"""Moore minimisation of edges whose guards are rows (``prefc.logic.cubes``), by hashing.

A row stands for a cube, or for the conjunction of two edges of DFAs over disjoint atoms
(``prefc.logic.cube_pairs``); ``Rows`` gives per row what the minimisation needs: its hash
weights, an exact identity of its guard, its least letter, and its cubes. The hash of a
state's function letter → block is the sum over its rows of ``r(block) · w(row)`` modulo
two primes near 2³², where ``w`` of a cube is ``Π_pos x_i · Π_neg y_i · Π_free (x_i + y_i)``
(the sum of its letters' weights ``Π x_i^bit · y_i^(1-bit)``: distinct letters are distinct
monomials, so distinct functions have distinct hash polynomials, and random points tell
them apart but with probability about atoms/2³² each), and ``w`` of a conjunction over
disjoint atoms is the product of its parts'. Equal functions always hash alike, so rounds
of regrouping by hash only ever merge too much; the final partition is checked exactly,
state by state against its block's first member (equal sorted rows, or else every pair of
meeting cubes into one block: the two DNFs cover every letter once each). The states of a
block that fail become one new block (a true distinction, so the partition stays coarser
than the minimal one) and the rounds resume.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from prefc.logic.dfa import dense
from prefc.logic.partition import bfs_order, ranges, runs

PRIMES = np.array([4294967291, 4294967279], dtype=np.uint64)
_RNG = np.random.default_rng(20261216)


def distinct(values: np.ndarray) -> np.ndarray:
    """The sorted distinct values (by sorting: ``np.unique`` without indices hashes, slower
    on large arrays, and imports ``numpy.ma`` on first use)."""
    s = np.sort(values)
    return s[np.r_[True, s[1:] != s[:-1]]] if len(s) else s


def literal_weights(n_atoms: int) -> list[tuple[list[int], list[int]]]:
    """Random literal weights (x per atom true, y per atom false), one pair per prime."""
    out = []
    for p in PRIMES.tolist():
        out.append((_RNG.integers(1, p, size=n_atoms).tolist(),
                    _RNG.integers(1, p, size=n_atoms).tolist()))
    return out


def cube_weights(pos: np.ndarray, neg: np.ndarray, n_atoms: int,
                 xy: list[tuple[list[int], list[int]]], scope: int | None = None
                 ) -> list[np.ndarray]:
    """Per prime, ``w`` of each cube over the atoms of ``scope`` (a mask; default all): a
    factor per atom for few cubes, else one table per byte of the masks, (pos byte · 256 +
    neg byte) → the byte's factor."""
    scope = (1 << n_atoms) - 1 if scope is None else scope
    bits = [b for b in range(n_atoms) if scope >> b & 1]
    few = len(pos) < 1 << 12
    out = []
    for p, (x, y) in zip(PRIMES.tolist(), xy, strict=True):
        prime = np.uint64(p)
        # per mask bit: the factor of (pos bit, neg bit) = (0, 0) free, (0, 1), (1, 0), (1, 1)
        factor = {b: np.array([(x[i] + y[i]) % p, y[i], x[i], 0], dtype=np.uint64)
                  for b in bits for i in [n_atoms - 1 - b]}
        w = np.ones(len(pos), dtype=np.uint64)
        if few:
            for b, f in factor.items():
                w = (w * f[((pos >> b) & 1) * 2 + ((neg >> b) & 1)]) % prime
            out.append(w)
            continue
        idx = np.arange(1 << 16)
        pb, nb = idx >> 8, idx & 255
        for lo in range(0, n_atoms, 8):
            inside = [b for b in bits if lo <= b < lo + 8]
            if not inside:
                continue
            table = np.ones(1 << 16, dtype=np.uint64)
            for b in inside:
                j = b - lo
                table = (table * factor[b][((pb >> j) & 1) * 2 + ((nb >> j) & 1)]) % prime
            code = ((pos >> lo) & 255) * 256 + ((neg >> lo) & 255)
            w = (w * table[code]) % prime
        out.append(w)
    return out


@dataclass
class Rows:
    """What minimisation needs of each row: ``weights`` (per prime), ``key`` (two ints
    of ``key_bits`` bits each, equal for rows of one guard: sufficient, not necessary),
    the least letter (``size``, ``mask``: fewest atoms, then the larger mask), and
    ``cubes(rows)``: the cubes of those rows as (pos, neg, index into ``rows``)."""

    weights: list[np.ndarray]
    key: tuple[np.ndarray, np.ndarray]
    key_bits: int
    size: np.ndarray
    mask: np.ndarray
    n_atoms: int
    cubes: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]


def _refine(block: np.ndarray, src_start: np.ndarray, tgt: np.ndarray,
            weights: list[np.ndarray]) -> np.ndarray:
    """Rounds of regrouping by the hash of letter → block until no block splits."""
    count = int(block.max()) + 1
    while True:
        hashes = []
        for prime, w in zip(PRIMES, weights, strict=True):
            r = _RNG.integers(1, int(prime), size=count, dtype=np.uint64)
            val = (r[block[tgt]] * w) % prime
            hashes.append(np.add.reduceat(val, src_start) % prime)
        key = (hashes[0] << np.uint64(32)) | hashes[1]
        new = dense(block * (1 << 40) + dense(key))  # < 2^23 blocks, < 2^40 hashes
        new_count = int(new.max()) + 1
        if new_count == count:
            return block
        block, count = new, new_count


def same_function(rows_a: tuple[np.ndarray, ...], rows_b: tuple[np.ndarray, ...]) -> bool:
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


def _sorted_rows(owner: np.ndarray, blk: np.ndarray, k1: np.ndarray, k2: np.ndarray,
                 n_owners: int, n_blocks: int, bits: int) -> np.ndarray:
    """The order of rows by (owner, block, k1, k2): one packed key where it fits."""
    if 2 * bits <= 62:
        lits = k1 << bits | k2
        if n_owners.bit_length() + n_blocks.bit_length() + 2 * bits <= 62:
            return np.argsort((owner * n_blocks + blk) << (2 * bits) | lits)
        return np.lexsort((lits, owner * n_blocks + blk))
    return np.lexsort((k2, k1, blk, owner))


def _unconfirmed(block: np.ndarray, src_start: np.ndarray, tgt: np.ndarray, rows: Rows
                 ) -> np.ndarray:
    """States whose function letter → block differs from their block's first member's."""
    n = len(block)
    _, first = np.unique(block, return_index=True)
    rep = first[block]
    multi = rep != np.arange(n)
    if not multi.any():
        return np.zeros(0, dtype=np.int64)
    count = np.diff(np.r_[src_start, len(tgt)])
    bad = np.flatnonzero(multi & (count != count[rep])).tolist()
    cand = np.flatnonzero(multi & (count == count[rep]))
    blk = block[tgt]
    k1, k2 = rows.key
    if len(cand):  # the rows of the candidates and their reps, each state's sorted
        states = distinct(np.r_[cand, rep[cand]])
        at, owner = ranges(src_start[states], count[states])
        o = _sorted_rows(owner, blk[at], k1[at], k2[at], len(states), n, rows.key_bits)
        s_at = at[o]  # sorted rows, in the states' ranges: position of a state's k-th row
        where = np.full(n, -1, dtype=np.int64)
        where[states] = np.r_[0, np.cumsum(count[states])[:-1]]
        c_at, c_owner = ranges(where[cand], count[cand])
        r_at = where[rep[cand]][c_owner] + (c_at - where[cand][c_owner])
        mine, theirs = s_at[c_at], s_at[r_at]
        differs = ((blk[mine] != blk[theirs]) | (k1[mine] != k1[theirs])
                   | (k2[mine] != k2[theirs]))
        bad += distinct(cand[c_owner[differs]]).tolist()
    wrong = []
    for s in bad:
        r = int(rep[s])
        sides = []
        for q in (s, r):
            idx = np.arange(src_start[q], src_start[q] + count[q])
            pos, neg, of = rows.cubes(idx)
            sides.append((blk[idx][of], pos, neg))
        if not same_function(sides[0], sides[1]):
            wrong.append(s)
    return np.asarray(wrong, dtype=np.int64)


@dataclass
class Quotient:
    """A minimal automaton's rows: ``rows`` (indices into the input's), their new source
    and target; ``n`` states; ``reps``: one original state per new state."""

    n: int
    rows: np.ndarray
    src: np.ndarray
    tgt: np.ndarray
    reps: np.ndarray


def minimal(n: int, src: np.ndarray, tgt: np.ndarray, rows: Rows, output: np.ndarray,
            initial: int, canonical: bool) -> Quotient:
    """Minimise (Moore, on ``output``; rows by source, every state with one at least) and
    number the quotient in BFS order, canonically if asked (a state's targets by their
    least letters)."""
    src_start = np.searchsorted(src, np.arange(n))
    block = dense(np.asarray(output))
    while True:
        block = _refine(block, src_start, tgt, rows.weights)
        wrong = _unconfirmed(block, src_start, tgt, rows)
        if not len(wrong):
            break
        # a hash collision: in each block, the states unlike its first member become one
        # new block, and the rounds go on
        block = block.copy()
        block[wrong] = block.max() + 1 + dense(block[wrong])
    return _quotient(block, src, tgt, rows, initial, canonical)


def _quotient(block: np.ndarray, src: np.ndarray, tgt: np.ndarray, rows: Rows,
              initial: int, canonical: bool) -> Quotient:
    n_blocks = int(block.max()) + 1
    present, first = np.unique(block, return_index=True)
    rep = np.zeros(n_blocks, dtype=np.int64)
    rep[present] = first
    if n_blocks == len(block):
        e = np.arange(len(src), dtype=np.int64)
    else:
        e = np.flatnonzero(rep[block[src]] == src)  # the rows of the representatives
    r_src, r_tgt = block[src[e]], block[tgt[e]]
    code = r_src * n_blocks + r_tgt
    by = np.argsort(code)  # rows by edge (in any order within one)
    code, r_src, r_tgt, e = code[by], r_src[by], r_tgt[by], e[by]
    heads, ends = runs(code)
    single = len(heads) == len(code)  # one row per edge
    m_src, m_tgt = r_src[heads], r_tgt[heads]
    if canonical:  # an edge's least letter: its rows' least (fewest atoms, larger mask)
        size, mask = rows.size[e], rows.mask[e]
        if single:
            m_size, m_mask = size, mask
        else:
            m_size = np.minimum.reduceat(size, heads)
            least = size == np.repeat(m_size, ends - heads)
            m_mask = np.maximum.reduceat(np.where(least, mask, -1), heads)
        width = rows.n_atoms
        if n_blocks.bit_length() + 6 + width <= 62:  # one packed key
            edge_order = np.argsort(((m_src * 64 + m_size) << width)
                                    + ((1 << width) - 1 - m_mask))
        else:
            edge_order = np.lexsort((-m_mask, m_src * 64 + m_size))
    else:
        edge_order = np.argsort(m_src, kind="stable")
    m_src, m_tgt = m_src[edge_order], m_tgt[edge_order]
    e_head, e_len = heads[edge_order], (ends - heads)[edge_order]
    edge_start = np.searchsorted(m_src, np.arange(n_blocks + 1))
    blocks_in_order, new_id = bfs_order(edge_start, m_tgt, int(block[initial]), n_blocks)
    edges_at, _ = ranges(edge_start[blocks_in_order],
                         edge_start[blocks_in_order + 1] - edge_start[blocks_in_order])
    if single:
        rows_at, row_edge = e_head[edges_at], np.arange(len(edges_at))
    else:
        rows_at, row_edge = ranges(e_head[edges_at], e_len[edges_at])
    return Quotient(len(blocks_in_order), e[rows_at], new_id[m_src[edges_at]][row_edge],
                    new_id[r_tgt[rows_at]], rep[blocks_in_order])
