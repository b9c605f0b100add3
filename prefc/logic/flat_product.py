"""Large Boolean combinations of two guarded DFAs, on edge arrays from product to quotient.

The reachable product is explored a BFS layer at a time with numpy (every pair of edges of
the layer's states at once; pairs of states indexed in a dense table), so the only work per
product edge left in Python is the conjunction of its two guards. Over shared atoms only
pairs of guards that meet are conjoined (bit tables over the shared atoms decide it), and a
state's guard into the deciding sink is the complement of its other guards' union wherever
that costs fewer operations than conjoining the pairs into the sink. Minimisation runs on the
same arrays (``prefc.logic.partition``), and so does the quotient, whose canonical order
(a state's targets by the least letters of their guards, see ``prefc.logic.symbolic``)
comes from the parts' letter keys when the atoms are disjoint. Only the minimal result is
turned into per-state edge tuples.
"""

from __future__ import annotations

from collections.abc import Sequence
from itertools import compress, pairwise
from operator import itemgetter

import numpy as np

from prefc.logic.budget import current_limits
from prefc.logic.guards import Guard, GuardSpace
from prefc.logic.partition import FlatEdges, bfs_order, exact_blocks, ranges, runs

MAX_PAIRS = 1 << 24  # state pairs beyond which the dense pair index is not used
_MASK_LIMIT = 1 << 62  # letter masks that fit an int64 (one bit per declared name)


class Csr:
    """The edges of one DFA as arrays: per state a range of ``tgt``/``guards``."""

    def __init__(self, edges: Sequence[Sequence[tuple[int, Guard]]]) -> None:
        counts = np.fromiter((len(e) for e in edges), np.int64, len(edges))
        self.count = counts
        self.start = np.r_[0, np.cumsum(counts)[:-1]].astype(np.int64)
        self.tgt = np.fromiter((t for e in edges for t, _ in e), np.int64, int(counts.sum()))
        self.guards = [g for e in edges for _, g in e]

    def letter_keys(self, space: GuardSpace) -> tuple[np.ndarray, np.ndarray] | None:
        """(size, mask) of every edge's least letter, None if a mask outgrows int64."""
        keys = space.letter_keys(self.guards)
        if any(-k[1] >= _MASK_LIMIT for k in keys):
            return None
        size = np.fromiter((k[0] for k in keys), np.int64, len(keys))
        mask = np.fromiter((-k[1] for k in keys), np.int64, len(keys))
        return size, mask


MAX_SHARED = 12  # shared atoms up to which pairs are filtered by their tables


def shared_tables(guards: Sequence[Guard], names: Sequence[str], space: GuardSpace
                  ) -> np.ndarray | None:
    """Per guard, the values of the shared atoms ``names`` that some letter of it has, as a
    bit table (row: uint64 words; bit k: the assignment whose i-th name is bit i of k):
    two guards over otherwise disjoint atoms meet iff their tables do."""
    if len(names) > MAX_SHARED:
        return None
    width = 1 << len(names)
    full = (1 << width) - 1
    column = {}
    for i, a in enumerate(names):
        column[a] = sum(1 << k for k in range(width) if k >> i & 1)
    memo: dict[int, int] = {int(space.true): full, int(space.false): 0}

    def table(u: Guard) -> int:
        k = int(u)
        got = memo.get(k)
        if got is None:
            name, low, high = space.branches(u)
            lo, hi = table(low), table(high)
            bits = column.get(name)
            got = lo | hi if bits is None else (hi & bits) | (lo & ~bits & full)
            memo[k] = got
        return got

    words = max(1, width // 64)
    out = np.zeros((len(guards), words), dtype=np.uint64)
    for row, g in enumerate(guards):
        t = table(g)
        for w in range(words):
            out[row, w] = (t >> (64 * w)) & 0xFFFFFFFFFFFFFFFF
    return out


class FlatProduct:
    """A reachable product: ``comps[q]`` the component states of product state ``q``,
    edges as arrays (``src`` non-decreasing) and, when known, their letter keys."""

    def __init__(self, comps: np.ndarray, src: np.ndarray, tgt: np.ndarray,
                 guards: list[Guard], keys: tuple[np.ndarray, np.ndarray] | None) -> None:
        self.comps, self.src, self.tgt, self.guards, self.keys = comps, src, tgt, guards, keys


def flat_product(a_edges: Sequence, a_initial: int, b_edges: Sequence, b_initial: int,
                 stop_a: frozenset[int], stop_b: frozenset[int], space: GuardSpace,
                 a_atoms: Sequence[str], b_atoms: Sequence[str], with_keys: bool
                 ) -> FlatProduct | None:
    """As ``prefc.logic.pair_product.pair_product``, on arrays; None where the pair index
    would be too large. Over shared atoms, only pairs of guards that agree on some values
    of the shared atoms are conjoined (``shared_tables``): no conjunction is false."""
    disjoint = set(a_atoms).isdisjoint(b_atoms)
    with_keys = with_keys and disjoint
    na, nb = len(a_edges), len(b_edges)
    if na * nb > MAX_PAIRS:
        return None
    A, B = Csr(a_edges), Csr(b_edges)
    keys_a = keys_b = None
    if with_keys:
        keys_a, keys_b = A.letter_keys(space), B.letter_keys(space)
        if keys_a is None or keys_b is None:
            keys_a = keys_b = None
    a_stop = np.zeros(na, dtype=bool)
    a_stop[list(stop_a)] = True
    b_stop = np.zeros(nb, dtype=bool)
    b_stop[list(stop_b)] = True
    false = space.false
    shared = None
    if not disjoint:
        names = sorted(set(a_atoms) & set(b_atoms))
        table_a = shared_tables(A.guards, names, space)
        table_b = shared_tables(B.guards, names, space) if table_a is not None else None
        if table_a is not None and table_b is not None:
            shared = (table_a, table_b)
    index = np.full(na * nb, -1, dtype=np.int64)
    code0 = a_initial * nb + b_initial
    index[code0] = 0
    comps = [np.array([code0])]
    n_known = 1
    sink = -1
    frontier = np.array([code0], dtype=np.int64)
    parts_src, parts_tgt, parts_size, parts_mask = [], [], [], []
    guards: list[Guard] = []
    limits = current_limits()
    while len(frontier):
        limits.check(n_known, len(guards))
        fid = index[frontier]
        qa, qb = frontier // nb, frontier % nb
        ia, own = ranges(A.start[qa], A.count[qa])
        ta = A.tgt[ia]
        sunk_a = a_stop[ta]
        ia_on, own_on = ia[~sunk_a], own[~sunk_a]
        ib, k = ranges(B.start[qb[own_on]], B.count[qb[own_on]])
        pa, powner = ia_on[k], own_on[k]
        ga, gb = A.guards, B.guards
        if shared is not None:  # only the pairs whose guards meet
            live = (shared[0][pa] & shared[1][ib]).any(axis=1)
            pa, ib, powner = pa[live], ib[live], powner[live]
        tb = B.tgt[ib]
        sunk_b = b_stop[tb]
        n_front = len(frontier)
        exhaustive = not disjoint and shared is None  # conjunctions may be false
        if exhaustive:
            by_complement = np.zeros(n_front, dtype=bool)
        else:  # the sink's guard as the complement of the others where that is cheaper
            n_as = np.bincount(own[sunk_a], minlength=n_front)
            n_bs = np.bincount(powner[sunk_b], minlength=n_front)
            n_stay = np.bincount(powner[~sunk_b], minlength=n_front)
            by_complement = (n_as + n_bs > 0) & (n_as + 2 * n_bs > n_stay)
        conj = ~sunk_b | ~by_complement[powner]
        at = np.flatnonzero(conj)
        if not exhaustive:  # the pairs that stay are edges: check before conjoining them
            limits.check(n_known, len(guards) + len(sunk_b) - int(sunk_b.sum()))
        pg = [ga[i] & gb[j] for i, j in zip(pa[at].tolist(), ib[at].tolist(), strict=True)]
        if exhaustive:
            live = np.fromiter((g != false for g in pg), bool, len(pg))
            if not live.all():
                pg = list(compress(pg, live.tolist()))
                pa, ib, powner, tb, sunk_b = (x[live] for x in (pa, ib, powner, tb, sunk_b))
            conj = np.ones(len(pa), dtype=bool)
        if keys_a is not None and keys_b is not None:
            p_size = keys_a[0][pa] + keys_b[0][ib]
            p_mask = keys_a[1][pa] | keys_b[1][ib]
        on = ~sunk_b
        stay_in_pg = on[conj]  # which conjunctions are of pairs that stay
        # into the sink: a-edges into a deciding state, pairs whose b-edge enters one
        sunk_owner = np.concatenate([own[sunk_a], powner[sunk_b]])
        if len(sunk_owner):
            if sink < 0:
                sink = n_known
                n_known += 1
            owners, unions = _sink_unions(
                own[sunk_a], [ga[i] for i in ia[sunk_a].tolist()],
                powner[sunk_b & conj], list(compress(pg, (~stay_in_pg).tolist())),
                powner[on], pg, stay_in_pg, sunk_owner, by_complement, space)
            guards.extend(unions)
            parts_src.append(fid[owners])
            parts_tgt.append(np.full(len(owners), sink, dtype=np.int64))
            if keys_a is not None and keys_b is not None:
                order = np.argsort(sunk_owner, kind="stable")
                so = sunk_owner[order]
                s_size = np.concatenate([keys_a[0][ia[sunk_a]], p_size[sunk_b]])[order]
                s_mask = np.concatenate([keys_a[1][ia[sunk_a]], p_mask[sunk_b]])[order]
                # the least key per owner: size up, then mask down
                by = np.lexsort((-s_mask, s_size, so))
                first = by[np.flatnonzero(np.r_[True, so[by][1:] != so[by][:-1]])]
                parts_size.append(s_size[first])
                parts_mask.append(s_mask[first])
        codes = A.tgt[pa[on]] * nb + tb[on]
        ids = index[codes]
        fresh = ids < 0
        if fresh.any():
            uniq, first_at = np.unique(codes[fresh], return_index=True)
            new_codes = uniq[np.argsort(first_at, kind="stable")]
            index[new_codes] = np.arange(n_known, n_known + len(new_codes))
            n_known += len(new_codes)
            comps.append(new_codes)
            ids = index[codes]
        else:
            new_codes = np.zeros(0, dtype=np.int64)
        parts_src.append(fid[powner[on]])
        parts_tgt.append(ids)
        guards.extend(compress(pg, stay_in_pg.tolist()) if len(sunk_owner) else pg)
        if keys_a is not None and keys_b is not None:
            parts_size.append(p_size[on])
            parts_mask.append(p_mask[on])
        frontier = new_codes
    all_codes = np.concatenate(comps)
    state_of = index[all_codes]
    n = n_known
    comp = np.zeros((n, 2), dtype=np.int64)
    comp[state_of, 0], comp[state_of, 1] = all_codes // nb, all_codes % nb
    src = np.concatenate(parts_src)
    tgt = np.concatenate(parts_tgt)
    keys = None
    if keys_a is not None and keys_b is not None:
        keys = (np.concatenate(parts_size), np.concatenate(parts_mask))
    if sink >= 0:
        comp[sink] = (min(stop_a), b_initial) if stop_a else (a_initial, min(stop_b))
        src, tgt = np.r_[src, sink], np.r_[tgt, sink]
        guards.append(space.true)
        if keys is not None:
            keys = (np.r_[keys[0], 0], np.r_[keys[1], 0])
    limits.check(n_known, len(guards))
    order = np.argsort(src, kind="stable")
    guards = [guards[i] for i in order.tolist()]
    if keys is not None:
        keys = (keys[0][order], keys[1][order])
    return FlatProduct(comp, src[order], tgt[order], guards, keys)


def _sink_unions(own_as: np.ndarray, g_as: list[Guard], own_bs: np.ndarray, g_bs: list[Guard],
                 own_stay: np.ndarray, pg: list[Guard], stay_in_pg: np.ndarray,
                 sunk_owner: np.ndarray, by_complement: np.ndarray, space: GuardSpace
                 ) -> tuple[np.ndarray, list[Guard]]:
    """Per frontier state with letters into the sink (ascending): the union of its guards
    into it, either of those parts (``g_as``: a-edges into a deciding state, ``g_bs``:
    conjoined pairs whose b-edge enters one) or, ``by_complement``, as the complement of the
    union of the pairs that stay (``pg`` where ``stay_in_pg``, owned by ``own_stay``)."""
    owners = np.unique(sunk_owner)
    parts: dict[int, list[Guard]] = {o: [] for o in owners.tolist()}
    flip = by_complement.tolist()
    for o, g in zip(own_as.tolist(), g_as, strict=True):
        if not flip[o]:
            parts[o].append(g)
    for o, g in zip(own_bs.tolist(), g_bs, strict=True):
        parts[o].append(g)
    stay_guards = compress(pg, stay_in_pg.tolist())
    for o, g in zip(own_stay.tolist(), stay_guards, strict=True):
        if flip[o]:
            parts[o].append(g)
    unions = []
    for o in owners.tolist():
        u = space.false
        for g in parts[o]:
            u = u | g
        unions.append(~u if flip[o] else u)
    return owners, unions


def with_fresh_initial(p: FlatProduct) -> tuple[np.ndarray, np.ndarray, list[Guard],
                                                tuple[np.ndarray, np.ndarray] | None]:
    """The edges with one more state (the last) that copies the edges of state 0: the
    initial state for the empty word, which no word re-enters."""
    n = len(p.comps)
    of0 = np.flatnonzero(p.src == 0)
    src = np.r_[p.src, np.full(len(of0), n, dtype=np.int64)]
    tgt = np.r_[p.tgt, p.tgt[of0]]
    guards = p.guards + [p.guards[i] for i in of0.tolist()]
    keys = None if p.keys is None else (np.r_[p.keys[0], p.keys[0][of0]],
                                        np.r_[p.keys[1], p.keys[1][of0]])
    return src, tgt, guards, keys


def flat_minimal(n: int, src: np.ndarray, tgt: np.ndarray, guards: list[Guard],
                 keys: tuple[np.ndarray, np.ndarray] | None, output: np.ndarray,
                 initial: int, space: GuardSpace, canonical: bool
                 ) -> tuple[list[tuple[tuple[int, Guard], ...]], np.ndarray]:
    """Minimise (Moore, on ``output``) and number the quotient in BFS order, canonically
    if asked; returns the edges per new state and one original state per new state."""
    block0 = np.unique(output, return_inverse=True)[1].reshape(-1).astype(np.int64)
    block = exact_blocks(FlatEdges.from_arrays(n, src, tgt, guards, space), block0)
    n_blocks = int(block.max()) + 1
    present, first = np.unique(block, return_index=True)
    rep = np.zeros(n_blocks, dtype=np.int64)
    rep[present] = first
    e = np.flatnonzero(rep[block[src]] == src)  # the edges of the representatives
    g_src, g_tgt = block[src[e]], block[tgt[e]]
    pair_code = g_src * n_blocks + g_tgt
    by = np.argsort(pair_code, kind="stable")
    gs, gt, code_by = g_src[by], g_tgt[by], pair_code[by]
    heads, ends = runs(code_by)
    edge_by = e[by]
    m_gid = edge_by[heads]  # guard of each merged edge: an index into pool
    pool = guards
    multi = np.flatnonzero(ends - heads > 1)
    if len(multi):
        pool = list(guards)
        edge_l = edge_by.tolist()
        for k in multi.tolist():  # unions only where edges merge
            h, t = int(heads[k]), int(ends[k])
            g = pool[edge_l[h]]
            for j in edge_l[h + 1:t]:
                g = g | pool[j]
            m_gid[k] = len(pool)
            pool.append(g)
    m_src, m_tgt = gs[heads], gt[heads]
    if canonical:
        if keys is not None:  # a union's key: the least of its parts'
            size_by, mask_by = keys[0][edge_by], keys[1][edge_by]
            m_size = np.minimum.reduceat(size_by, heads)
            least = size_by == np.repeat(m_size, ends - heads)
            m_mask = np.maximum.reduceat(np.where(least, mask_by, -1), heads)
        else:
            lk = space.letter_keys(pool[i] for i in m_gid.tolist())
            if any(-k[1] >= _MASK_LIMIT for k in lk):
                merged = [pool[i] for i in m_gid.tolist()]
                return _python_order(merged, m_src, m_tgt, lk, block[initial], n_blocks,
                                     rep)
            m_size = np.fromiter((k[0] for k in lk), np.int64, len(lk))
            m_mask = np.fromiter((-k[1] for k in lk), np.int64, len(lk))
        row_order = np.lexsort((-m_mask, m_src * 64 + m_size))  # sizes: at most 63 names
    else:
        first_edge = np.minimum.reduceat(by, heads)
        row_order = np.lexsort((first_edge, m_src))
    m_src, m_tgt, m_gid = m_src[row_order], m_tgt[row_order], m_gid[row_order]
    row_start = np.searchsorted(m_src, np.arange(n_blocks + 1))
    blocks_in_order, new_id = bfs_order(row_start, m_tgt, int(block[initial]), n_blocks)
    row_len = row_start[blocks_in_order + 1] - row_start[blocks_in_order]
    at, _ = ranges(row_start[blocks_in_order], row_len)
    at_gid = m_gid[at].tolist()
    out_guards = itemgetter(*at_gid)(pool) if len(at_gid) > 1 else [pool[i] for i in at_gid]
    pairs = list(zip(new_id[m_tgt[at]].tolist(), out_guards, strict=True))
    bounds = np.r_[0, np.cumsum(row_len)].tolist()
    out = [tuple(pairs[lo:hi]) for lo, hi in pairwise(bounds)]
    return out, rep[blocks_in_order]


def _python_order(merged: list[Guard], m_src: np.ndarray, m_tgt: np.ndarray,
                  lk: list[tuple[int, int]], root: int, n_blocks: int, rep: np.ndarray
                  ) -> tuple[list[tuple[tuple[int, Guard], ...]], np.ndarray]:
    """The canonical BFS numbering with letter keys that outgrow int64."""
    rows: list[list[tuple[tuple[int, int], int, Guard]]] = [[] for _ in range(n_blocks)]
    for s, t, k, g in zip(m_src.tolist(), m_tgt.tolist(), lk, merged, strict=True):
        rows[s].append((k, t, g))
    new_id = [-1] * n_blocks
    new_id[root] = 0
    order = [root]
    out = []
    head = 0
    while head < len(order):
        b = order[head]
        head += 1
        row = []
        for _, t, g in sorted(rows[b], key=lambda item: item[0]):
            if new_id[t] < 0:
                new_id[t] = len(order)
                order.append(t)
            row.append((new_id[t], g))
        out.append(tuple(row))
    return out, rep[np.asarray(order, dtype=np.int64)]
