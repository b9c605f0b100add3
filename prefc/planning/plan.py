"""The solve plan of a product: the condensation of its state graph (strongly connected
components) in topological levels, each level's states grouped by their number of choices."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.csgraph as csg

from prefc.base.diagnostics import Diagnostic, PrefcError
from prefc.base.graphs import end_components
from prefc.planning.product import ProductMDP


@dataclass
class Group:
    lo: int  # slice of the level's states
    hi: int
    row_lo: int  # slice of the level's rows: row_lo + c·(hi-lo)
    c: int  # choices per state


@dataclass
class Level:
    states: np.ndarray
    rows: np.ndarray  # product rows, grouped as ``groups`` say
    T: sp.csr_matrix  # transitions[rows]
    groups: list[Group]
    cyclic: bool
    base: np.ndarray | None = None  # first row (in T) of each state
    count: np.ndarray | None = None  # choices of each state
    cmax: int = 0
    _TT: sp.csr_matrix | None = None
    _distinct: tuple[sp.csr_matrix, np.ndarray | None] | None = None

    @property
    def TT(self) -> sp.csr_matrix:
        if self._TT is None:
            self._TT = self.T.T.tocsr()
        return self._TT

    @property
    def distinct(self) -> tuple[sp.csr_matrix, np.ndarray | None]:
        """(the distinct rows of T, the distinct row of each row of T) — or (T, None) when
        they would not save a fifth of the rows. ``Tu @ V`` then ``[inv]`` is ``T @ V``
        bit for bit: equal rows hold equal entries in the same (sorted) order."""
        if self._distinct is None:
            self._distinct = distinct_rows(self.T)
        return self._distinct

    def q_values(self, V: np.ndarray) -> np.ndarray:
        """``T @ V``, each distinct row computed once."""
        Tu, inv = self.distinct
        return Tu @ V if inv is None else (Tu @ V)[inv]


_MIX = (np.uint64(0x9E3779B97F4A7C15), np.uint64(0xC2B2AE3D27D4EB4F),
        np.uint64(0x165667B19E3779F9), np.uint64(0xFF51AFD7ED558CCD))


def _scramble(x: np.ndarray) -> np.ndarray:
    """A 64-bit finaliser (xor-shift-multiply), in place on a uint64 array."""
    x ^= x >> np.uint64(33)
    x *= _MIX[3]
    x ^= x >> np.uint64(29)
    return x


def _row_hashes(T: sp.csr_matrix) -> np.ndarray:
    """A 64-bit hash per row of its stored (column, value) entries, position by position."""
    length = np.diff(T.indptr)
    pos = np.arange(T.nnz, dtype=np.uint64)
    pos -= np.repeat(T.indptr[:-1], length).astype(np.uint64)
    with np.errstate(over="ignore"):
        h = T.indices.astype(np.uint64) * _MIX[0]
        h ^= T.data.astype(np.float64).view(np.uint64) * _MIX[1]
        h ^= pos * _MIX[2]
        del pos
        _scramble(h)
        sums = np.add.reduceat(np.append(h, np.uint64(0)), T.indptr[:-1])
        sums[length == 0] = 0
        sums ^= length.astype(np.uint64) * _MIX[2]
        return _scramble(sums)


def _same_as(T: sp.csr_matrix, rows: np.ndarray, reps: np.ndarray) -> bool:
    """Whether each row in ``rows`` has exactly the stored entries of its ``reps`` row."""
    length = np.diff(T.indptr)
    if not np.array_equal(length[rows], length[reps]):
        return False
    n = length[rows]
    offset = np.arange(int(n.sum())) - np.repeat(np.cumsum(n) - n, n)
    mine = np.repeat(T.indptr[rows], n) + offset
    theirs = np.repeat(T.indptr[reps], n) + offset
    return bool(np.array_equal(T.indices[mine], T.indices[theirs])
                and np.array_equal(T.data[mine], T.data[theirs]))


def row_classes(T: sp.csr_matrix) -> np.ndarray:
    """A class id per row of a CSR matrix: rows with exactly equal stored entries (the same
    columns and values, in the same order) share one; ids are numbered by first row.

    Rows are grouped by a 64-bit hash and every grouping is checked entry by entry, so a
    collision costs a slower exact pass, never a wrong class (memory: a few words per
    entry, not a record as wide as the longest row for every row)."""
    if T.shape[0] == 0:
        return np.zeros(0, dtype=np.int64)
    _, first, inv = np.unique(_row_hashes(T), return_index=True, return_inverse=True)
    inv = inv.reshape(-1)
    reps = first[inv]
    others = np.flatnonzero(reps != np.arange(T.shape[0]))
    if _same_as(T, others, reps[others]):
        return _numbered_by_first(first, inv)
    return _exact_row_classes(T)


def _exact_row_classes(T: sp.csr_matrix) -> np.ndarray:
    """row_classes without hashing (for a hash collision): rows as fixed-width records,
    sorted; ids numbered by first row."""
    length = np.diff(T.indptr)
    width = max(1, int(length.max(initial=0)))  # (an all-empty matrix: one padding column)
    at = np.repeat(np.arange(T.shape[0]), length) * width + (
        np.arange(T.nnz) - np.repeat(T.indptr[:-1], length))
    cols = np.full(T.shape[0] * width, -1, dtype=np.int64)
    vals = np.zeros(T.shape[0] * width, dtype=np.int64)
    cols[at] = T.indices
    vals[at] = T.data.astype(np.float64).view(np.int64)
    rec = np.ascontiguousarray(np.hstack([length[:, None].astype(np.int64),
                                          cols.reshape(-1, width), vals.reshape(-1, width)]))
    _, first, inv = np.unique(rec.view(np.dtype((np.void, rec.dtype.itemsize * rec.shape[1])))
                              .ravel(), return_index=True, return_inverse=True)
    return _numbered_by_first(first, inv.reshape(-1))


def _numbered_by_first(first: np.ndarray, inv: np.ndarray) -> np.ndarray:
    """Class ids renumbered in the order of their first rows (``first``: each class's first
    row, ``inv``: each row's class)."""
    rank = np.empty(first.size, dtype=np.int64)
    rank[np.argsort(first, kind="stable")] = np.arange(first.size)
    return rank[inv]


# Beyond this many entries, the copy of the distinct rows (and row_classes' few words per
# entry) cost more memory than sharing rows saves time.
ROW_CLASSES_MAX_NNZ = 2_000_000


def distinct_rows(T: sp.csr_matrix, min_saving: float = 0.2
                  ) -> tuple[sp.csr_matrix, np.ndarray | None]:
    """The distinct rows of a CSR matrix with sorted indices (exactly equal columns and
    values) and the inverse map; (T, None) when fewer than ``min_saving`` of them repeat,
    or when T has more than ROW_CLASSES_MAX_NNZ entries."""
    if not T.has_sorted_indices or T.shape[0] == 0 or T.nnz > ROW_CLASSES_MAX_NNZ:
        return T, None
    inv = row_classes(T)
    n_distinct = int(inv.max()) + 1
    if n_distinct > (1.0 - min_saving) * T.shape[0]:
        return T, None
    first = np.full(n_distinct, T.shape[0], dtype=np.int64)
    np.minimum.at(first, inv, np.arange(T.shape[0]))
    return T[first], inv


Forward = tuple[sp.csr_matrix, list[tuple[int, int, int, slice | np.ndarray]]]


@dataclass
class Plan:
    levels: list[Level]  # solve order: nearest to the terminals first
    acyclic: bool
    n_components: int
    forward: list[Forward] | None = None  # see forward_matrices


def state_graph(product: ProductMDP) -> sp.csr_matrix:
    """(n, n) adjacency: x → y iff some choice of x reaches y."""
    T = product.transitions
    owner = product.choice_state()
    rows = np.repeat(owner, np.diff(T.indptr))
    g = sp.csr_matrix((np.ones(T.nnz, dtype=np.int8), (rows, T.indices)),
                      shape=(product.n_states, product.n_states))
    g.sum_duplicates()
    return g


def levels_of(labels: np.ndarray, n_comp: int, g: sp.csr_matrix) -> np.ndarray:
    """Height of each component in the condensation (0 = no successors), by Kahn layering."""
    coo = g.tocoo()
    a, b = labels[coo.row], labels[coo.col]
    keep = a != b
    cond = sp.csr_matrix((np.ones(int(keep.sum()), dtype=np.int8), (a[keep], b[keep])),
                         shape=(n_comp, n_comp))
    cond.sum_duplicates()
    cond.data[:] = 1
    outdeg = np.diff(cond.indptr).astype(np.int64)
    pred = cond.T.tocsr()
    height = np.full(n_comp, -1, dtype=np.int64)
    layer = np.flatnonzero(outdeg == 0)
    h = 0
    while layer.size:
        height[layer] = h
        p = pred[layer].indices
        dec = np.bincount(p, minlength=n_comp)
        outdeg -= dec
        layer = np.flatnonzero((outdeg == 0) & (dec > 0))
        h += 1
    return height


def make_plan(product: ProductMDP) -> Plan:
    """Levels of the condensation, each with its rows gathered and grouped by choice count."""
    g = state_graph(product)
    n_comp, labels = csg.connected_components(g, directed=True, connection="strong")
    sizes = np.bincount(labels, minlength=n_comp)
    selfloop = np.zeros(n_comp, dtype=bool)
    diag = g.diagonal() > 0
    selfloop[labels[diag]] = True
    cyclic_comp = (sizes > 1) | selfloop
    height = levels_of(labels, n_comp, g)
    st_height = height[labels]
    counts = np.diff(product.row_starts)
    term = product.is_terminal()
    dead = (~term) & (counts == 0)
    if dead.any():
        raise PrefcError([Diagnostic.error(
            "E0506", f"{int(dead.sum())} product states have no choice and are not terminal "
            f"(first: product state {int(np.flatnonzero(dead)[0])})")])
    levels: list[Level] = []
    order = np.lexsort((np.arange(product.n_states), counts, st_height))
    bounds = np.searchsorted(st_height[order], np.arange(st_height.max() + 2))
    for h in range(1, st_height.max() + 1):
        states = order[bounds[h]:bounds[h + 1]]
        states = states[~term[states]]
        if states.size == 0:
            continue
        c = counts[states]
        rows = (np.repeat(product.row_starts[states], c)
                + np.arange(int(c.sum())) - np.repeat(np.cumsum(c) - c, c))
        groups = []
        cuts = np.flatnonzero(np.diff(c)) + 1
        starts = np.concatenate(([0], cuts))
        ends = np.concatenate((cuts, [states.size]))
        row_lo = 0
        for lo, hi in zip(starts, ends, strict=True):
            cc = int(c[lo])
            groups.append(Group(int(lo), int(hi), row_lo, cc))
            row_lo += cc * int(hi - lo)
        cyc = bool(cyclic_comp[labels[states]].any())
        base = np.concatenate(([0], np.cumsum(c)[:-1])).astype(np.int64)
        levels.append(Level(states, rows, product.transitions[rows], groups, cyc,
                             base, c.astype(np.int64), int(c.max())))
    return Plan(levels, not bool(cyclic_comp.any()), int(n_comp))


def improper_states(product: ProductMDP) -> np.ndarray:
    """States of end components that avoid the terminals (empty iff every policy is proper)."""
    comps, _ = end_components(product.transitions, product.row_starts, product.is_terminal())
    return np.sort(np.concatenate([np.zeros(0, np.int64), *comps]))
