"""Shared multi-terminal decision diagrams: the moves of DFAs whose states reach too many
targets for a guard per edge.

One state's moves are a reduced ordered diagram over the atoms (``atoms[i]`` is tested at
level i) whose leaves are its successor states, and all states share one node table,
hash-consed: equal subfunctions are one node. A conjunction of independent parts
multiplies the targets of a state, not the nodes: case_08_50_05 of the random
conjunctions (eight parts over 28 atoms) has 49,152 states with ≈1.85·10⁹ guarded edges,
which no row per edge holds, in 925,696 nodes (MONA's automaton: 974,848 BDD nodes).

A reference is a node index (≥ 0) or a leaf ``~state`` (< 0). Nodes are stored deepest
level first, so every node's children come before it, and a level is one slice.

The atoms are tested in the variable order of the guard space (``ordered``), into which
``ltlf_to_symbolic`` declares a formula's atoms in the order they first appear, as
ltlf2dfa declares MONA's variables: a part's atoms are then adjacent, and its moves branch
once per part (in sorted order case_08_50_05 has 27 million nodes instead of a million),
and BDD guards convert node by node. Letter orders do not depend on it: a least letter is
read off the masks (``leaf_paths``).
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from prefc.logic.cube_partition import distinct
from prefc.logic.cubes import LazyEdges
from prefc.logic.guards import Guard, GuardSpace
from prefc.logic.partition import runs

PAIRS_PER_BATCH = 1 << 21  # (root, node) pairs a traversal holds at once, about
KEY_ATOMS = 57  # atoms up to which a letter's size and mask fit one int64 (leaf_paths)


def ordered(atoms: Iterable[str], space: GuardSpace) -> tuple[str, ...]:
    """``atoms`` in the order diagrams test them: the variable order of ``space``."""
    names = list(atoms)
    for a in names:
        space.var(a)  # declared, if new
    return tuple(sorted(names, key=space.bdd.level_of_var))


@dataclass(frozen=True, eq=False)
class Diagrams:
    """The moves of ``len(roots)`` states as one shared diagram over ``atoms``."""

    atoms: tuple[str, ...]
    level: np.ndarray  # per node: the index of the atom it tests (non-increasing)
    lo: np.ndarray  # per node: the reference where that atom is false
    hi: np.ndarray  # and where it is true
    roots: np.ndarray  # per state: the reference of its moves

    @property
    def n_states(self) -> int:
        return len(self.roots)

    @property
    def bits(self) -> np.ndarray:
        return level_bits(self.atoms)

    @property
    def n_nodes(self) -> int:
        return len(self.level)

    def ref_level(self, refs: np.ndarray) -> np.ndarray:
        """The level of each reference; leaves lie below the last atom."""
        out = np.full(len(refs), len(self.atoms), dtype=np.int64)
        inner = refs >= 0
        out[inner] = self.level[refs[inner]]
        return out


def level_bits(atoms: Sequence[str]) -> np.ndarray:
    """Per level, its atom's bit in letter masks (``prefc.logic.cubes``: the i-th of the
    sorted atoms is bit ``n - 1 - i``)."""
    rank = {a: i for i, a in enumerate(sorted(atoms))}
    n = len(atoms)
    return np.array([1 << (n - 1 - rank[a]) for a in atoms], dtype=np.int64)


def level_slices(level: np.ndarray, n_atoms: int) -> list[tuple[int, int, int]]:
    """``(level, start, end)`` of the nodes of each level present, deepest first, for
    nodes stored deepest level first."""
    key = -level
    wanted = -np.arange(n_atoms - 1, -1, -1)
    starts = np.searchsorted(key, wanted, side="left").tolist()
    ends = np.searchsorted(key, wanted, side="right").tolist()
    return [(n_atoms - 1 - i, s, e) for i, (s, e) in enumerate(zip(starts, ends, strict=True))
            if e > s]


def relabelled(refs: np.ndarray, node_map: np.ndarray, leaf_map: np.ndarray) -> np.ndarray:
    """References with node ``k`` renamed ``node_map[k]`` and leaf ``t`` renamed
    ``leaf_map[t]`` (a reference itself: a node index or ``~state``)."""
    out = np.empty_like(refs)
    leaf = refs < 0
    out[leaf] = leaf_map[~refs[leaf]]
    out[~leaf] = node_map[refs[~leaf]]
    return out


def rebuilt(level: np.ndarray, lo: np.ndarray, hi: np.ndarray, roots: np.ndarray,
            leaf_map: np.ndarray, n_atoms: int
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The reduced, hash-consed diagram of nodes stored deepest level first, with leaf
    ``t`` renamed ``leaf_map[t]``: its nodes ``(level, lo, hi)`` (numbered by level, then
    by their children) and the reference of each root. Equal subfunctions are one node,
    so two states' moves are equal iff their roots are."""
    n_leaves = len(leaf_map)
    canon = np.empty(len(level), dtype=np.int64)
    width = len(level) + n_leaves + 1

    leaf_refs = ~leaf_map

    def mapped(refs: np.ndarray) -> np.ndarray:
        return relabelled(refs, canon, leaf_refs)

    levels, los, his = [], [], []
    count = 0
    for lvl, start, end in level_slices(level, n_atoms):
        low, high = mapped(lo[start:end]), mapped(hi[start:end])
        here = canon[start:end]
        same = low == high
        here[same] = low[same]
        keep = np.flatnonzero(~same)
        code = (low[keep] + n_leaves) * width + (high[keep] + n_leaves)
        uniq, first, inverse = np.unique(code, return_index=True, return_inverse=True)
        here[keep] = count + inverse.reshape(-1)
        levels.append(np.full(len(uniq), lvl, dtype=np.int64))
        los.append(low[keep[first]])
        his.append(high[keep[first]])
        count += len(uniq)
    if not levels:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty, empty, mapped(roots)
    return np.concatenate(levels), np.concatenate(los), np.concatenate(his), mapped(roots)


def from_cubes(n_states: int, atoms: Sequence[str], src: np.ndarray, tgt: np.ndarray,
               pos: np.ndarray, neg: np.ndarray, space: GuardSpace) -> Diagrams:
    """The diagrams, over ``ordered(atoms, space)``, of edges given as cube rows
    (``prefc.logic.cubes``: ``src`` non-decreasing, each state's rows disjoint and
    complete; the i-th of the sorted ``atoms`` is bit ``n - 1 - i`` of the masks). Each
    state's rows are a group, split level by level at the levels some of its rows test,
    until the rows of a group all have one target."""
    n_atoms = len(atoms)
    levels = ordered(atoms, space)
    bits = level_bits(levels)
    split_at = np.full(n_states, -1, dtype=np.int64)  # per group: its level, -1 a leaf
    lo_of = np.zeros(n_states, dtype=np.int64)  # per split group: its two parts
    leaf_of = np.full(n_states, -1, dtype=np.int64)  # per leaf group: the target
    rows = (src, tgt, pos, neg)  # (group, target, masks), by group

    def settled(rows):
        """The rows of the groups with more than one target (the others become leaves)."""
        group, tgt = rows[0], rows[1]
        if not len(group):
            return rows
        starts, ends = runs(group)
        single = np.minimum.reduceat(tgt, starts) == np.maximum.reduceat(tgt, starts)
        leaf_of[group[starts[single]]] = tgt[starts[single]]
        live = np.repeat(~single, ends - starts)
        return tuple(x[live] for x in rows)

    rows = settled(rows)
    for lvl in range(n_atoms):
        group, tgt, pos, neg = rows
        if not len(group):
            break
        bit = bits[lvl]
        starts, _ = runs(group)
        splits = group[starts[np.logical_or.reduceat(((pos | neg) & bit) != 0, starts)]]
        if not len(splits):
            continue
        n_groups = len(split_at)
        rank = np.full(n_groups, -1, dtype=np.int64)
        rank[splits] = np.arange(len(splits))
        split_at[splits] = lvl
        lo_of[splits] = n_groups + 2 * np.arange(len(splits))
        grow = np.full(2 * len(splits), -1, dtype=np.int64)
        split_at, lo_of, leaf_of = (np.r_[x, grow] for x in (split_at, lo_of, leaf_of))
        r = rank[group]
        keep, split = r < 0, r >= 0
        to_lo = split & ((pos & bit) == 0)
        to_hi = split & ((neg & bit) == 0)
        new_group = np.r_[group[keep], lo_of[group[to_lo]], lo_of[group[to_hi]] + 1]
        order = np.argsort(new_group, kind="stable")
        rows = (new_group[order],
                *(np.r_[x[keep], x[to_lo], x[to_hi]][order] for x in (tgt, pos, neg)))
        rows = settled(rows)
    assert not len(rows[0]), "the rows of a state overlap or leave letters out"
    nodes = np.flatnonzero(split_at >= 0)
    nodes = nodes[np.argsort(-split_at[nodes], kind="stable")]  # deepest level first
    ref = ~leaf_of
    ref[nodes] = np.arange(len(nodes))
    level, lo, hi, roots = rebuilt(split_at[nodes], ref[lo_of[nodes]], ref[lo_of[nodes] + 1],
                                   ref[:n_states], np.arange(n_states), n_atoms)
    return Diagrams(levels, level, lo, hi, roots)


def from_guards(edges: Sequence[Sequence[tuple[int, Guard]]], atoms: Sequence[str],
                space: GuardSpace) -> Diagrams:
    """The diagrams, over ``ordered(atoms, space)``, of BDD-guarded edges (disjoint and
    complete per state): the guards of a state are walked down together, one Shannon
    step at the top variable of any of them, until one target is left."""
    levels = ordered(atoms, space)
    at = {a: i for i, a in enumerate(levels)}
    false = space.false
    made: dict[tuple[int, int, int], int] = {}
    memo: dict[tuple[tuple[int, ...], tuple[int, ...]], int] = {}
    true = space.true
    level: list[int] = []
    lo: list[int] = []
    hi: list[int] = []

    split: dict[int, tuple[int, int, Guard, Guard]] = {}  # per guard: level, var, cofactors

    def cofactors(k: int, g: Guard) -> tuple[int, int, Guard, Guard]:
        got = split.get(k)
        if got is None:
            var, g0, g1 = space.branches(g)
            got = split[k] = (g.level, at[var], g0, g1)
        return got

    def walk(targets: tuple[int, ...], guards: tuple[Guard, ...]) -> int:
        if targets.count(targets[0]) == len(targets):
            return ~targets[0]
        keys = tuple(map(int, guards))
        memo_key = (targets, keys)
        got = memo.get(memo_key)
        if got is not None:
            return got
        parts = [cofactors(k, g) if g != true else None for k, g in zip(keys, guards,
                                                                        strict=True)]
        top = min(p[0] for p in parts if p is not None)
        var = next(p[1] for p in parts if p is not None and p[0] == top)
        lows, highs = [], []
        for t, g, p in zip(targets, guards, parts, strict=True):
            g0, g1 = (p[2], p[3]) if p is not None and p[0] == top else (g, g)
            if g0 != false:
                lows.append((t, g0))
            if g1 != false:
                highs.append((t, g1))
        below = (var, walk(*_columns(lows)), walk(*_columns(highs)))
        if below[1] == below[2]:
            ref = below[1]
        else:
            ref = made.get(below, len(level))
            if ref == len(level):
                made[below] = ref
                level.append(below[0])
                lo.append(below[1])
                hi.append(below[2])
        memo[memo_key] = ref
        return ref

    roots = np.array([walk(*_columns(row)) for row in edges], dtype=np.int64)
    lvl = np.array(level, dtype=np.int64)
    order = np.argsort(-lvl, kind="stable")  # deepest level first
    index = np.empty(len(order), dtype=np.int64)
    index[order] = np.arange(len(order))
    leaves = ~np.arange(len(edges), dtype=np.int64)
    moved = [relabelled(np.array(x, dtype=np.int64)[order], index, leaves) for x in (lo, hi)]
    out = rebuilt(lvl[order], *moved, relabelled(roots, index, leaves),
                  np.arange(len(edges)), len(levels))
    return Diagrams(levels, *out)


def _columns(items: Sequence[tuple[int, Guard]]) -> tuple[tuple[int, ...], tuple[Guard, ...]]:
    targets, guards = zip(*items, strict=True)
    return targets, guards


def of_edges(edges: Sequence[Any], atoms: Sequence[str], space: GuardSpace) -> Diagrams:
    """The diagrams of a DFA's edges: kept (``DiagramEdges``), from cube rows
    (``prefc.logic.cubes.LazyEdges``) or from BDD guards."""
    if isinstance(edges, DiagramEdges):
        return edges.diagrams
    if isinstance(edges, LazyEdges):
        c = edges.cubes
        return from_cubes(c.n, c.atoms, c.src, c.tgt, c.pos, c.neg, space)
    return from_guards(edges, atoms, space)


# --------------------------------------------------------------------------------------------
# Reading the leaves under roots
# --------------------------------------------------------------------------------------------


def bucketed(buckets: list[list[Any]], lvl: np.ndarray, *cols: np.ndarray) -> None:
    """Append the entries of ``cols`` to the bucket of their level ``lvl``: one tuple of
    column slices per level met (the bare slice for one column)."""
    if not len(lvl):
        return
    order = np.argsort(lvl, kind="stable")
    lvl = lvl[order]
    for start, end in zip(*runs(lvl), strict=True):
        sel = order[start:end]
        part = tuple(c[sel] for c in cols)
        buckets[int(lvl[start])].append(part if len(part) > 1 else part[0])


def _by_level(d: Diagrams, buckets: list[list[Any]], ref: np.ndarray,
              *cols: np.ndarray) -> None:
    """Append ``(ref, *cols)`` to the bucket of each reference's level."""
    bucketed(buckets, d.ref_level(ref), ref, *cols)


def leaf_paths(d: Diagrams, roots: np.ndarray, keyed: bool
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every (root, leaf) pair below ``roots``: the root's position, the leaf, and (if
    ``keyed``) the least letter leading there as one integer, smaller for a smaller
    letter in the canonical order of ``GuardSpace.letter_key``: its size above the bits
    of the atoms it leaves out (masks as ``level_bits``; at most ``KEY_ATOMS`` atoms).
    Top-down over the levels, one entry per (root, node) with its least letter so far:
    extending a path by a suffix keeps the order of two prefixes (sizes and masks add up,
    whatever the order of the levels), so the least one is kept alone."""
    n_atoms = len(d.atoms)
    assert not keyed or n_atoms <= KEY_ATOMS
    step = (np.int64(1) << np.int64(n_atoms)) - d.bits  # a level's atom taken: size + 1
    width = d.n_nodes + d.n_states + 1
    buckets: list[list[tuple[np.ndarray, ...]]] = [[] for _ in range(n_atoms + 1)]
    start = np.full(len(roots), (1 << n_atoms) - 1, dtype=np.int64)  # no atom taken yet
    _by_level(d, buckets, roots, np.arange(len(roots), dtype=np.int64), start)

    def least(level_items):
        ref, owner, key = (np.concatenate(x) for x in zip(*level_items, strict=True))
        code = owner * width + ref + d.n_states
        if not keyed:
            code = distinct(code)
            return code % width - d.n_states, code // width, code
        order = np.argsort(code)
        code, key = code[order], key[order]
        starts, _ = runs(code)
        return (code[starts] % width - d.n_states, code[starts] // width,
                np.minimum.reduceat(key, starts))

    for lvl in range(n_atoms):
        if not buckets[lvl]:
            continue
        ref, owner, key = least(buckets[lvl])
        buckets[lvl] = []
        _by_level(d, buckets, d.lo[ref], owner, key)
        _by_level(d, buckets, d.hi[ref], owner, key + step[lvl])
    if not buckets[n_atoms]:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty, empty
    ref, owner, key = least(buckets[n_atoms])
    return owner, ~ref, key


def next_size(size: int, work: int) -> int:
    """The next batch size of a traversal whose batch of ``size`` roots met ``work`` pairs:
    at most four times larger, and about ``PAIRS_PER_BATCH`` pairs."""
    return max(1, min(4 * size, size * PAIRS_PER_BATCH // max(1, work)))


def _leaf_batches(d: Diagrams, keyed: bool
                  ) -> Iterator[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """``leaf_paths`` of all states, in consecutive batches sized by ``next_size``."""
    start, size = 0, 1
    while start < d.n_states:
        got = leaf_paths(d, d.roots[start:start + size], keyed)
        yield got
        start += size
        size = next_size(size, len(got[0]))


def count_edges(d: Diagrams, stop_above: int | None = None) -> int:
    """The guarded edges (distinct (state, target) pairs); with ``stop_above``, counting
    stops as soon as there are more (the count so far is returned)."""
    total = 0
    for owner, _, _ in _leaf_batches(d, keyed=False):
        total += len(owner)
        if stop_above is not None and total > stop_above:
            break
    return total


def least_letters(d: Diagrams) -> list[frozenset[str]]:
    """The least letter of every guarded edge (each distinct once), as sets of atoms."""
    n = len(d.atoms)
    names = sorted(d.atoms)
    keys = [distinct(key) for _, _, key in _leaf_batches(d, keyed=True)]
    out = []
    for key in distinct(np.concatenate(keys)).tolist() if keys else []:
        mask = ~key & ((1 << n) - 1)
        out.append(frozenset(a for i, a in enumerate(names) if mask >> (n - 1 - i) & 1))
    return out


def edge_order(d: Diagrams, states: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each state's targets in the order of their least letters: (position in
    ``states``, target), by position."""
    owner, leaf, key = leaf_paths(d, d.roots[states], keyed=True)
    order = np.lexsort((key, owner))
    return owner[order], leaf[order]


def same_moves(a: Diagrams, b: Diagrams, space: GuardSpace) -> bool:
    """Whether state ``q`` of ``a`` and of ``b`` move alike on every letter, for every
    ``q`` (both ordered by ``space``): their diagrams, hash-consed together, have equal
    roots."""
    if a.n_states != b.n_states:
        return False
    atoms = ordered(set(a.atoms) | set(b.atoms), space)
    at = {x: i for i, x in enumerate(atoms)}
    shift = np.r_[np.zeros(a.n_nodes, dtype=np.int64), np.full(b.n_nodes, a.n_nodes)]
    level = np.r_[np.array([at[x] for x in a.atoms], dtype=np.int64)[a.level],
                  np.array([at[x] for x in b.atoms], dtype=np.int64)[b.level]]
    order = np.argsort(-level, kind="stable")
    index = np.empty(len(order), dtype=np.int64)
    index[order] = np.arange(len(order))
    leaves = ~np.arange(a.n_states, dtype=np.int64)

    def joined(x: np.ndarray, y: np.ndarray, offset: np.ndarray) -> np.ndarray:
        refs = np.r_[x, y]
        return relabelled(np.where(refs >= 0, refs + offset, refs), index, leaves)

    shift_roots = np.r_[np.zeros(a.n_states, dtype=np.int64), np.full(b.n_states, a.n_nodes)]
    roots = rebuilt(level[order], joined(a.lo, b.lo, shift)[order],
                    joined(a.hi, b.hi, shift)[order], joined(a.roots, b.roots, shift_roots),
                    np.arange(a.n_states), len(atoms))[3]
    return bool(np.array_equal(roots[:a.n_states], roots[a.n_states:]))


def table(d: Diagrams, bits: np.ndarray, column: dict[str, int]) -> np.ndarray:
    """The successor of every state on every letter (``bits[i, column[a]]``: atom ``a``
    is in letter ``i``), one level of all the diagrams at a time, in chunks of states."""
    at = np.array([column[a] for a in d.atoms] or [0], dtype=np.int64)
    n_letters = bits.shape[0]
    out = np.empty((d.n_states, n_letters), dtype=np.int32)
    step = max(1, PAIRS_PER_BATCH // max(1, n_letters))
    for start in range(0, d.n_states, step):
        refs = np.repeat(d.roots[start:start + step, None], n_letters, axis=1)
        inner = np.flatnonzero(refs >= 0)
        while len(inner):
            ref = refs.flat[inner]
            taken = bits[inner % n_letters, at[d.level[ref]]]
            refs.flat[inner] = np.where(taken, d.hi[ref], d.lo[ref])
            inner = inner[refs.flat[inner] >= 0]
        out[start:start + step] = ~refs
    return out


# --------------------------------------------------------------------------------------------
# Guards on demand
# --------------------------------------------------------------------------------------------


def guards(d: Diagrams, space: GuardSpace) -> list[tuple[tuple[int, Guard], ...]]:
    """Per state, ``(target, guard)`` in the order of the targets' least letters."""
    below: list[dict[int, Guard]] = []
    for k in range(d.n_nodes):  # children first
        x = space.var(d.atoms[int(d.level[k])])
        merged: dict[int, Guard] = {}
        for ref, lit in ((int(d.lo[k]), ~x), (int(d.hi[k]), x)):
            for t, g in (below[ref].items() if ref >= 0 else ((~ref, space.true),)):
                g = g & lit
                merged[t] = merged[t] | g if t in merged else g
        below.append(merged)
    owner, leaf = edge_order(d, np.arange(d.n_states))
    out: list[list[tuple[int, Guard]]] = [[] for _ in range(d.n_states)]
    roots = d.roots.tolist()
    for q, t in zip(owner.tolist(), leaf.tolist(), strict=True):
        r = roots[q]
        out[q].append((t, below[r][t] if r >= 0 else space.true))
    return [tuple(row) for row in out]


class DiagramEdges(Sequence):
    """The per-state ``(target, guard)`` tuples of ``Diagrams``, built on first access;
    the counts and the sinks are read off the diagram."""

    def __init__(self, diagrams: Diagrams, space: GuardSpace, n_edges: int | None = None
                 ) -> None:
        self.diagrams = diagrams
        self.space = space
        self._built: list[Any] | None = None
        self._n_edges = n_edges

    def __len__(self) -> int:
        return self.diagrams.n_states

    def __getitem__(self, i: Any) -> Any:
        if self._built is None:
            self._built = guards(self.diagrams, self.space)
        return self._built[i]

    def __iter__(self) -> Any:
        if self._built is None:
            self._built = guards(self.diagrams, self.space)
        return iter(self._built)

    @property
    def n_edges(self) -> int:
        if self._n_edges is None:
            self._n_edges = count_edges(self.diagrams)
        return self._n_edges

    def sinks(self, accepting: np.ndarray, value: bool) -> frozenset[int]:
        """States whose every move loops, with acceptance ``value``."""
        roots = self.diagrams.roots
        loops = roots == ~np.arange(len(roots))
        return frozenset(np.flatnonzero(loops & (accepting == value)).tolist())
