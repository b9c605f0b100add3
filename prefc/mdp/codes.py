"""State codes: their index (code -> id) and the vectorised range helpers the explorers use."""

from __future__ import annotations

import math

import numpy as np

FLOAT_EXACT = 1 << 52  # codes below this divide exactly as binary64


# a valuation space up to this many times the dense limit gets its dense table once the
# codes looked up number a DENSE_AFTER-th of it (a wide model: a table costs about what
# hashing that many codes does; a deep or sparse one never pays for the table's pages)
DENSE_LATER = 4
DENSE_AFTER = 16


class CodeIndex:
    """State code -> id: a dense table for small valuation spaces, else a hash table with
    linear probing, probed for a whole array of codes at once (at most a quarter full:
    few rounds of probing, each a few numpy calls on the codes still unplaced)."""

    def __init__(self, space: int, dense_limit: int):
        self.space, self.looked = space, 0
        self.later = dense_limit < space <= DENSE_LATER * dense_limit
        self.dense = self._dense() if space <= dense_limit else None
        self.n = 0
        self._alloc(1 << 12)

    def _dense(self) -> np.ndarray:
        # the dense table holds id + 1 (0: absent), so that it starts as zeroed memory the
        # system maps page by page as codes land there, not as a table filled up front
        return np.zeros(self.space, dtype=np.int32)

    def _to_dense(self) -> None:
        self.later = False
        self.dense = self._dense()
        used = self.keys >= 0
        self.dense[self.keys[used]] = self.vals[used] + 1
        self._alloc(1 << 12)  # the hash table is not used again

    def _alloc(self, cap: int) -> None:
        self.bits = cap.bit_length() - 1
        self.keys = np.full(cap, -1, dtype=np.int64)
        self.vals = np.zeros(cap, dtype=np.int64)

    def _slot(self, codes: np.ndarray) -> np.ndarray:
        h = codes.astype(np.uint64) * np.uint64(0x9E3779B97F4A7C15)  # Fibonacci hashing
        return (h >> np.uint64(64 - self.bits)).astype(np.int64)

    def lookup(self, codes: np.ndarray) -> np.ndarray:
        if self.later:
            self.looked += len(codes)
            if self.looked * DENSE_AFTER >= self.space:
                self._to_dense()
        if self.dense is not None:
            out = self.dense[codes].astype(np.int64)
            out -= 1
            return out
        out = np.full(codes.shape, -1, dtype=np.int64)
        # where each code missing from the table met an empty slot: where :meth:`add` may
        # start probing for it (while the table is not reallocated)
        self.ends = ends = np.empty(codes.shape, dtype=np.int64)
        pending = np.arange(len(codes))
        slot = self._slot(codes)
        mask = len(self.keys) - 1
        while len(pending):
            found = self.keys[slot]
            hit = found == codes[pending]
            out[pending[hit]] = self.vals[slot[hit]]
            more = found >= 0
            ends[pending[~more]] = slot[~more]
            more &= ~hit
            pending, slot = pending[more], (slot[more] + 1) & mask
        return out

    def add(self, codes: np.ndarray, ids: np.ndarray, ends: np.ndarray | None = None) -> None:
        """Add new codes (distinct, not in the index yet); ``ends``: their :attr:`ends` of
        the last lookup, if no code was added since."""
        if self.dense is not None:
            self.dense[codes] = ids + 1
            return
        if 4 * (self.n + len(codes)) > len(self.keys):
            ends = None
            cap = len(self.keys)
            while 4 * (self.n + len(codes)) > cap:
                cap *= 2
            old_keys, old_vals = self.keys, self.vals
            used = old_keys >= 0
            self._alloc(cap)
            self.n = 0
            self._insert(old_keys[used], old_vals[used])
        self._insert(codes, ids, ends)

    def _insert(self, codes: np.ndarray, ids: np.ndarray, ends: np.ndarray | None = None
                ) -> None:
        # linear probing: a code's probe sequence is full up to the empty slot its lookup
        # met, so probing may start there
        mask = len(self.keys) - 1
        slot = self._slot(codes) if ends is None else ends
        self.n += len(codes)
        while len(codes):
            free = self.keys[slot] < 0
            self.keys[slot[free]] = codes[free]  # of several codes for one slot, one wins
            won = free & (self.keys[slot] == codes)
            self.vals[slot[won]] = ids[won]
            codes, ids, slot = codes[~won], ids[~won], (slot[~won] + 1) & mask


CHUNK = 1 << 20  # entries per step of the chunked helpers: temporaries stay small


def ranges(starts: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """The concatenation of ``arange(s, s + n)`` for each (s, n)."""
    keep = lengths > 0
    s, n = starts[keep], lengths[keep]
    if not len(n):
        return np.empty(0, dtype=np.int64)
    out = np.ones(int(n.sum()), dtype=np.int64)
    out[0] = s[0]
    out[(np.cumsum(n) - n)[1:]] = s[1:] - s[:-1] - n[:-1] + 1
    return np.cumsum(out, out=out)


def take_ranges(arrays: list[np.ndarray], starts: np.ndarray, lengths: np.ndarray
                ) -> list[np.ndarray]:
    """``[a[ranges(starts, lengths)] for a in arrays]``, some ranges at a time into the
    outputs (the index array of all the entries is never built)."""
    ends = offsets(lengths)
    outs = [np.empty(int(ends[-1]), dtype=a.dtype) for a in arrays]
    if not ends[-1]:
        return outs
    cuts = np.unique(np.searchsorted(ends, np.arange(0, ends[-1], CHUNK), side="right") - 1)
    for a, b in zip(cuts.tolist(), [*cuts[1:].tolist(), len(lengths)], strict=True):
        idx = ranges(starts[a:b], lengths[a:b])
        for src, out in zip(arrays, outs, strict=True):
            np.take(src, idx, out=out[ends[a] : ends[b]])
    return outs


def remap(values: np.ndarray, table: np.ndarray) -> np.ndarray:
    """``values`` replaced, in place, by ``table[values]`` (-1 stays -1), a chunk at a time."""
    ext = np.append(table, -1)
    for lo in range(0, len(values), CHUNK):
        part = values[lo : lo + CHUNK]
        np.take(ext, part, out=part, mode="wrap")
    return values


def offsets(lengths: np.ndarray) -> np.ndarray:
    """``[0, l0, l0 + l1, ...]`` (int64): the start of each range and the end of the last,
    written into one array (no concatenated copies of a long cumsum)."""
    out = np.empty(len(lengths) + 1, dtype=np.int64)
    out[0] = 0
    np.cumsum(lengths, out=out[1:])
    return out


def owners(lengths: np.ndarray) -> np.ndarray:
    """``np.repeat(arange(len(lengths)), lengths)``, without np.repeat's cost per range."""
    total = int(lengths.sum())
    if not total:
        return np.empty(0, dtype=np.int64)
    ends = np.cumsum(lengths)[:-1]
    out = np.bincount(ends[ends < total], minlength=total)
    return np.cumsum(out, out=out)


def distinct(a: np.ndarray) -> np.ndarray:
    """The sorted distinct values (np.unique's hash path is slow on many distinct ints)."""
    s = np.sort(a)
    return s[np.concatenate([[True], s[1:] != s[:-1]])] if len(s) else s


def first_seen(a: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``np.unique(a, return_index=True, return_inverse=True)`` of a non-empty 1-d array,
    without its wrapper's cost on a small array."""
    order = np.argsort(a, kind="stable")
    s = a[order]
    head = np.empty(len(s), dtype=bool)
    head[0] = True
    np.not_equal(s[1:], s[:-1], out=head[1:])
    group = np.cumsum(head)
    group -= 1
    inverse = np.empty(len(a), dtype=np.int64)
    inverse[order] = group
    return s[head], order[head], inverse


def level_order(starts: np.ndarray, ends: np.ndarray, succ: np.ndarray, max_levels: int
                ) -> np.ndarray | None:
    """The states reachable from state 0 in breadth-first order, one vectorised step per
    level: state ``s``'s successors are ``succ[starts[s]:ends[s]]`` (-1: none), visited in
    that order. None past ``max_levels`` levels (a deep graph: a step per level costs more
    than one search in C)."""
    n = len(starts)
    seen = np.zeros(n, dtype=bool)
    seen[0] = True
    mark = np.zeros(n, dtype=np.int64)
    frontier = np.zeros(1, dtype=np.int64)
    levels = [frontier]
    while len(frontier):
        if len(levels) > max_levels:
            return None
        dst = succ[ranges(starts[frontier], ends[frontier] - starts[frontier])]
        dst = dst[dst >= 0]
        dst = dst[~seen[dst]]
        pos = np.arange(len(dst))
        mark[dst[::-1]] = pos[::-1]  # of repeated states, the first occurrence's position
        frontier = dst[mark[dst] == pos]
        seen[frontier] = True
        levels.append(frontier)
    return np.concatenate(levels)


def decode_codes(codes: np.ndarray, lo: np.ndarray, radix: np.ndarray, extra: int = 0
                 ) -> np.ndarray:
    """The valuations (one row per state) of mixed-radix codes (variable 0 the most
    significant digit, value = digit + ``lo``), and ``extra`` more rows of -1 (s⊥);
    column-major (Fortran order): each variable's column is contiguous, and no transposing
    copy is made."""
    n, k = len(codes), len(radix)
    # filled one variable at a time, as rows of the transpose (columns of a row-major
    # array are strided: writing them costs several times more)
    out_t = np.empty((k, n + extra), dtype=np.int64)
    out_t[:, n:] = -1
    if not k:
        return out_t.T
    if math.prod(radix.tolist()) <= FLOAT_EXACT:  # float division is exact, and faster
        q, qq, rest = codes.astype(np.float64), np.empty(n), np.empty(n)
        for i in range(k - 1, -1, -1):
            r = float(radix[i])
            np.floor(np.divide(q, r, out=qq), out=qq)
            out_t[i, :n] = np.subtract(q, np.multiply(qq, r, out=rest), out=rest)
            q, qq = qq, q
    else:
        q = codes
        for i in range(k - 1, -1, -1):
            q, out_t[i, :n] = np.divmod(q, radix[i])
    out_t[:, :n] += lo[:, None]
    return out_t.T
