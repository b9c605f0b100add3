"""DFAs over an explicit alphabet, on non-empty words, and their algorithms.

A letter is a frozenset of the atoms true in it (atoms absent from a letter are false). Every
DFA here is complete over its alphabet and never accepts the empty word: traces are non-empty
(DESIGN.md §4), so the initial state is rejecting — a language ``L ⊆ Σ⁺``.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from prefc.logic.alphabet import Letter


@dataclass(frozen=True, eq=False)
class DFA:
    """A complete DFA over an explicit alphabet; ``delta[q, i]`` reads ``alphabet[i]``."""

    alphabet: tuple[Letter, ...]
    delta: np.ndarray  # int32 (n_states, n_letters)
    accepting: np.ndarray  # bool (n_states,)
    initial: int = 0

    @property
    def n_states(self) -> int:
        return int(self.delta.shape[0])

    @property
    def n_letters(self) -> int:
        return len(self.alphabet)

    def run(self, word: Iterable[int]) -> int:
        """The state reached from the initial state by a word of letter indices."""
        q = self.initial
        for a in word:
            q = int(self.delta[q, a])
        return q

    def same_as(self, other: DFA) -> bool:
        """Structural identity (same alphabet, numbering, transitions and acceptance)."""
        return (
            self.alphabet == other.alphabet
            and self.initial == other.initial
            and np.array_equal(self.delta, other.delta)
            and np.array_equal(self.accepting, other.accepting)
        )


def accepts_word(dfa: DFA, word: Sequence[Letter]) -> bool:
    """Whether the DFA accepts a word given as letters (the empty word never)."""
    index = {letter: i for i, letter in enumerate(dfa.alphabet)}
    return bool(dfa.accepting[dfa.run(index[frozenset(x)] for x in word)]) if word else False


# --------------------------------------------------------------------------------------------
# Moore minimisation and canonical numbering (shared with prefc.preference.pdfa)
# --------------------------------------------------------------------------------------------


def _reachable(delta: np.ndarray, initial: int) -> np.ndarray:
    """Bool mask of the states reachable from ``initial`` (frontier-vectorised BFS)."""
    seen = np.zeros(delta.shape[0], dtype=bool)
    seen[initial] = True
    frontier = np.array([initial], dtype=np.int64)
    while frontier.size:
        hit = np.zeros(delta.shape[0], dtype=bool)
        hit[delta[frontier].ravel()] = True
        frontier = np.flatnonzero(hit & ~seen)
        seen[frontier] = True
    return seen


def dense(labels: np.ndarray) -> np.ndarray:
    """Relabel to 0..k-1, equal labels equal, in the sorted order of the labels."""
    return np.unique(labels, return_inverse=True)[1].reshape(-1).astype(np.int64)


def _moore_blocks(delta: np.ndarray, output: np.ndarray) -> np.ndarray:
    """Coarsest partition refining ``output`` that is stable under every letter (Moore)."""
    block = dense(output)
    count = int(block.max()) + 1 if block.size else 0
    if delta.shape[1] == 0 or count == block.size:
        return block
    while True:
        sig = np.concatenate([block[:, None], block[delta]], axis=1)
        new = _dense_rows(sig)
        new_count = int(new.max()) + 1
        if new_count == count:
            return new
        block, count = new, new_count


def _dense_rows(rows: np.ndarray) -> np.ndarray:
    """Class id per row, equal rows sharing an id."""
    rows = np.ascontiguousarray(rows, dtype=np.int64)
    if rows.shape[1] == 1:
        return dense(rows[:, 0])
    view = rows.view(np.dtype((np.void, rows.dtype.itemsize * rows.shape[1]))).ravel()
    return np.unique(view, return_inverse=True)[1].reshape(-1).astype(np.int64)


def bfs_order(delta: np.ndarray, initial: int) -> np.ndarray:
    """States in canonical BFS order from ``initial`` (letters in alphabet order).

    Layer by layer: a new state's rank is its first occurrence in the rows of the current layer
    read in order, which is exactly the order a FIFO queue would discover it.
    """
    n = delta.shape[0]
    seen = np.zeros(n, dtype=bool)
    seen[initial] = True
    layers = [np.array([initial], dtype=np.int64)]
    frontier = layers[0]
    first = np.empty(n, dtype=np.int64)
    while frontier.size:
        flat = delta[frontier].ravel()
        first.fill(flat.size)
        np.minimum.at(first, flat, np.arange(flat.size, dtype=np.int64))
        cand = np.flatnonzero((first < flat.size) & ~seen)
        new = cand[np.argsort(first[cand], kind="stable")]
        seen[new] = True
        layers.append(new)
        frontier = new
    return np.concatenate(layers).astype(np.int64)


def moore_minimize(
    delta: np.ndarray, output: np.ndarray, initial: int
) -> tuple[np.ndarray, int, np.ndarray, np.ndarray]:
    """Minimal Moore machine (reachable part) with canonical BFS numbering.

    Returns ``(delta', 0, rep, new_of_old)``: the new transition table (initial state 0); for
    each new state one original state it stands for (so outputs are ``output[rep]``); for each
    original state its new state (-1 if unreachable).
    """
    delta = np.asarray(delta)
    output = np.asarray(output)
    reach = _reachable(delta, initial)
    old_ids = np.flatnonzero(reach)
    remap = np.full(delta.shape[0], -1, dtype=np.int64)
    remap[old_ids] = np.arange(old_ids.size)
    sub = delta if old_ids.size == delta.shape[0] else remap[delta[old_ids]]
    block = _moore_blocks(sub, output[old_ids])
    n_blocks = int(block.max()) + 1
    rep_of_block = np.unique(block, return_index=True)[1]  # first member of each block
    qdelta = block[sub[rep_of_block]]
    order = bfs_order(qdelta, int(block[remap[initial]]))
    new_of_block = np.empty(n_blocks, dtype=np.int64)
    new_of_block[order] = np.arange(n_blocks)
    new_delta = new_of_block[qdelta[order]].astype(np.int32)
    rep = old_ids[rep_of_block[order]]
    new_of_old = np.full(delta.shape[0], -1, dtype=np.int64)
    new_of_old[old_ids] = new_of_block[block]
    return new_delta, 0, rep, new_of_old


def minimize(dfa: DFA) -> DFA:
    """The minimal complete DFA of the same language, canonically numbered (BFS)."""
    delta, init, rep, _ = moore_minimize(dfa.delta, dfa.accepting.astype(np.int8), dfa.initial)
    return DFA(dfa.alphabet, delta, dfa.accepting[rep].astype(bool), init)


def fresh_initial(
    delta: np.ndarray, accepting: np.ndarray, initial: int
) -> tuple[np.ndarray, np.ndarray, int]:
    """The parts plus a new rejecting initial state (a copy of ``initial``) no word re-enters."""
    n = delta.shape[0]
    new_delta = np.concatenate([delta, delta[initial][None, :]], axis=0).astype(np.int32)
    new_acc = np.concatenate([accepting.astype(bool), [False]])
    return new_delta, new_acc, n


# --------------------------------------------------------------------------------------------
# Product reachability (shared with prefc.preference.pdfa)
# --------------------------------------------------------------------------------------------


def product_reach(
    deltas: Sequence[np.ndarray],
    initials: Sequence[int],
    stop: Callable[[np.ndarray], bool] | None = None,
) -> tuple[np.ndarray, np.ndarray | None]:
    """The reachable part of the synchronous product, layer by layer (vectorised over letters).

    Returns ``(components, delta)``: ``components[s]`` is the tuple of component states of
    product state ``s`` (state 0 is the initial one) and ``delta[s, a]`` its successor. If
    ``stop`` is given it is called with the component rows of each new layer; when it returns
    True the search ends early and ``delta`` is None.
    """
    k = len(deltas)
    n_letters = int(deltas[0].shape[1]) if k else 0
    sizes = [int(d.shape[0]) for d in deltas]
    total = 1
    for s in sizes:
        total *= max(s, 1)
    if total < 2**62:
        return _product_codes(deltas, initials, sizes, n_letters, stop)
    return _product_rows(deltas, initials, n_letters, stop)


_DENSE_LIMIT = 1 << 24  # product sizes up to this use a direct code -> id table


def _product_codes(deltas, initials, sizes, n_letters, stop):
    k = len(deltas)
    mult = np.ones(k, dtype=np.int64)
    for i in range(k - 2, -1, -1):
        mult[i] = mult[i + 1] * sizes[i + 1]
    init = np.asarray(initials, dtype=np.int64).reshape(1, k)
    if stop is not None and stop(init):
        return init, None
    init_code = int((init[0] * mult).sum())
    known_codes = np.array([init_code], dtype=np.int64)
    known_ids = np.array([0], dtype=np.int64)
    total = int(mult[0]) * sizes[0] if k else 1
    dense = None
    if total <= _DENSE_LIMIT:
        dense = np.full(total, -1, dtype=np.int32)
        dense[init_code] = 0
    comps_parts = [init]
    rows_parts: list[np.ndarray] = []
    frontier = init
    n = 1
    code_t = np.int32 if total < 2**31 else np.int64
    scaled = [(np.asarray(d, np.int64) * mult[i]).astype(code_t) for i, d in enumerate(deltas)]
    while frontier.shape[0]:
        codes = scaled[0][frontier[:, 0]] if k else np.zeros((1, n_letters), code_t)
        for i in range(1, k):
            codes += scaled[i][frontier[:, i]]
        if dense is not None:  # direct table: no sorting at all
            ids = dense[codes]
            fresh = ids < 0
            fresh_codes = codes[fresh]
            mark = np.zeros(dense.size, dtype=bool)
            mark[fresh_codes] = True
            new_codes = np.flatnonzero(mark).astype(np.int64)
            dense[new_codes] = np.arange(n, n + new_codes.size, dtype=np.int32)
            n += new_codes.size
            ids[fresh] = dense[fresh_codes]
        else:
            uniq = np.unique(codes)
            pos = np.minimum(np.searchsorted(known_codes, uniq), known_codes.size - 1)
            new_codes = uniq[known_codes[pos] != uniq]
            new_ids = np.arange(n, n + new_codes.size, dtype=np.int64)
            n += new_codes.size
            if new_codes.size:
                all_codes = np.concatenate([known_codes, new_codes])
                all_ids = np.concatenate([known_ids, new_ids])
                srt = np.argsort(all_codes, kind="stable")
                known_codes, known_ids = all_codes[srt], all_ids[srt]
            ids = known_ids[np.searchsorted(known_codes, codes)]
        rows_parts.append(ids.astype(np.int32, copy=False))
        new_comps = (new_codes[:, None] // mult[None, :]) % np.asarray(sizes, dtype=np.int64)
        if stop is not None and new_comps.shape[0] and stop(new_comps):
            return np.concatenate([*comps_parts, new_comps]), None
        comps_parts.append(new_comps)
        frontier = new_comps
    comps = np.concatenate(comps_parts)
    delta = np.concatenate(rows_parts) if rows_parts else np.zeros((1, n_letters), np.int32)
    return comps, delta.astype(np.int32, copy=False)


def _product_rows(deltas, initials, n_letters, stop):
    k = len(deltas)
    init = np.asarray(initials, dtype=np.int64).reshape(1, k)
    if stop is not None and stop(init):
        return init, None
    index: dict[bytes, int] = {init[0].tobytes(): 0}
    comps_parts = [init]
    rows_parts: list[np.ndarray] = []
    frontier = init
    d64 = [np.asarray(d, dtype=np.int64) for d in deltas]
    while frontier.shape[0]:
        succ = np.stack([d64[i][frontier[:, i]] for i in range(k)], axis=2).reshape(-1, k)
        uniq, inv = np.unique(succ, axis=0, return_inverse=True)
        ids = np.empty(uniq.shape[0], dtype=np.int64)
        new_rows = []
        for j in range(uniq.shape[0]):
            key = uniq[j].tobytes()
            got = index.get(key)
            if got is None:
                got = len(index)
                index[key] = got
                new_rows.append(uniq[j])
            ids[j] = got
        rows_parts.append(ids[inv.reshape(-1)].reshape(frontier.shape[0], n_letters))
        new_comps = np.array(new_rows, dtype=np.int64).reshape(-1, k)
        if stop is not None and new_comps.shape[0] and stop(new_comps):
            return np.concatenate([*comps_parts, new_comps]), None
        comps_parts.append(new_comps)
        frontier = new_comps
    return np.concatenate(comps_parts), np.concatenate(rows_parts).astype(np.int32)


# --------------------------------------------------------------------------------------------
# Decision procedures and Boolean operations (on non-empty words)
# --------------------------------------------------------------------------------------------


def _aligned(a: DFA, b: DFA) -> np.ndarray:
    """``b``'s transition table with columns in ``a``'s letter order."""
    if a.alphabet == b.alphabet:
        return b.delta
    if set(a.alphabet) != set(b.alphabet) or len(a.alphabet) != len(b.alphabet):
        raise ValueError("DFAs over different alphabets")
    idx = {letter: i for i, letter in enumerate(b.alphabet)}
    return b.delta[:, [idx[x] for x in a.alphabet]]


def _nonempty_reached(dfa: DFA) -> np.ndarray:
    """Bool mask of states reached by some non-empty word."""
    if dfa.n_letters == 0:
        return np.zeros(dfa.n_states, dtype=bool)
    seen = np.zeros(dfa.n_states, dtype=bool)
    frontier = np.array([dfa.initial])
    while frontier.size:
        hit = np.zeros(dfa.n_states, dtype=bool)
        hit[dfa.delta[frontier].ravel()] = True
        frontier = np.flatnonzero(hit & ~seen)
        seen[frontier] = True
    return seen


def is_empty(d: DFA) -> bool:
    """No non-empty word is accepted (also for a ``SymbolicDFA``)."""
    if not isinstance(d, DFA):
        return d.is_empty()
    return not bool(d.accepting[_nonempty_reached(d)].any())


def is_universal(d: DFA) -> bool:
    """Every non-empty word is accepted."""
    return bool(d.accepting[_nonempty_reached(d)].all())


def _product_dfa(a: DFA, b: DFA, op: Callable[[np.ndarray, np.ndarray], np.ndarray]) -> DFA:
    comps, delta = product_reach([a.delta, _aligned(a, b)], [a.initial, b.initial])
    acc = op(a.accepting[comps[:, 0]], b.accepting[comps[:, 1]])
    acc[0] = False  # the empty word
    return minimize(DFA(a.alphabet, delta, acc, 0))


def intersection(a: DFA, b: DFA) -> DFA:
    return _product_dfa(a, b, np.logical_and)


def union(a: DFA, b: DFA) -> DFA:
    return _product_dfa(a, b, np.logical_or)


def complement(d: DFA) -> DFA:
    """Σ⁺ minus the language."""
    delta, acc, init = fresh_initial(d.delta, ~d.accepting, d.initial)
    acc[init] = False
    return minimize(DFA(d.alphabet, delta, acc, init))


def equivalent(a: DFA, b: DFA) -> bool:
    """Same language on non-empty words (reachable product only, early exit)."""
    bd = _aligned(a, b)
    if a.n_letters == 0:
        return True
    initials = [a.initial, b.initial]

    def differ(rows: np.ndarray) -> bool:
        return bool((a.accepting[rows[:, 0]] != b.accepting[rows[:, 1]]).any())

    def stop(rows: np.ndarray) -> bool:  # the initial pair stands for the empty word
        if rows.shape[0] == 1 and rows[0].tolist() == initials:
            return False
        return differ(rows)

    comps, delta = product_reach([a.delta, bd], initials, stop=stop)
    if delta is None:
        return False
    return not ((delta == 0).any() and differ(comps[:1]))


def union_covers(dfas: Sequence[DFA]) -> bool:
    """Every non-empty word is accepted by some DFA (reachable product only, early exit)."""
    dfas = list(dfas)
    if not dfas:
        return False
    base = dfas[0]
    if base.n_letters == 0:
        return True
    deltas = [base.delta] + [_aligned(base, d) for d in dfas[1:]]
    accs = [d.accepting for d in dfas]
    initials = [d.initial for d in dfas]

    def uncovered(rows: np.ndarray) -> bool:
        hit = np.zeros(rows.shape[0], dtype=bool)
        for i, acc in enumerate(accs):
            hit |= acc[rows[:, i]]
        return not bool(hit.all())

    def stop(rows: np.ndarray) -> bool:  # the initial product state stands for the empty word
        if rows.shape[0] == 1 and rows[0].tolist() == initials:
            return False
        return uncovered(rows)

    comps, delta = product_reach(deltas, initials, stop=stop)
    if delta is None:
        return False
    return not ((delta == 0).any() and uncovered(comps[:1]))
