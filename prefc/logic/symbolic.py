"""DFAs over a symbolic alphabet: each state has a few edges labelled by guards (BDDs).

The alphabet of a ``SymbolicDFA`` is the powerset of its ``atoms``; its guards only mention
those. Per state the guards are disjoint, non-false and cover every letter (complete), with one
edge per target. As for the explicit ``DFA`` (``prefc.logic.dfa``) words are non-empty and the
initial state is rejecting. ``minimize`` numbers states in the same canonical BFS order as the
explicit ``minimize`` over the powerset alphabet (a state's targets in the order of their least
letters), so ``to_explicit`` of a minimal symbolic DFA is the explicit minimal DFA.

Large products of two DFAs keep their edges compact and are minimised on them: wide ones
(the targets of a state multiply) on shared diagrams whose leaves are the targets
(``DiagramEdges``, ``prefc.logic.diagrams``), narrow ones over at most 62 atoms on rows
(``LazyEdges``: of cubes, ``prefc.logic.cubes``, or of pairs of edges,
``prefc.logic.cube_pairs``). The ``(target, guard)`` tuples are built when a consumer
first reads ``edges``, while ``n_states``, ``n_edges``, ``same_as`` and further products
need none.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from prefc.logic import cube_pairs, cubes, diagram_product, diagrams
from prefc.logic.alphabet import Letter, letter_sort_key
from prefc.logic.budget import current_limits
from prefc.logic.dfa import DFA, minimize
from prefc.logic.flat_product import flat_minimal, flat_product, with_fresh_initial
from prefc.logic.guards import SPACE, Guard, GuardSpace
from prefc.logic.pair_product import pair_product
from prefc.logic.partition import FlatEdges, exact_blocks

Edges = tuple[tuple[int, Guard], ...]  # (target, guard) per edge of one state
VECTORISED_FROM = 2_000  # edges from which minimisation refines all states at once
FLAT_FROM = 20_000  # edge pairs (|E_a|·|E_b|) from which a product runs on edge arrays
CUBES_UP_TO = cubes.MAX_ATOMS  # atoms up to which those run on cube rows (prefc.logic.cubes)
CUBES_PER_EDGE = 5.0  # row pairs per edge pair up to which they do (bench_ltlf.py: random)
CUBES_SHARED = 1 / 3  # and the share of atoms both have: most row pairs of more do not meet
DIAGRAMS_DEGREE = 64.0  # mean out-degrees' product from which products (of FLAT_FROM edge
# pairs) run on diagrams (prefc.logic.diagrams); narrower ones stay on rows (bench_ltlf.py)
LAZY = (cubes.LazyEdges, diagrams.DiagramEdges)  # edges read off compact forms


@dataclass(frozen=True, eq=False)
class SymbolicDFA:
    """A complete DFA whose edges carry guards; ``edges[q]`` lists ``(target, guard)``."""

    atoms: tuple[str, ...]
    edges: Sequence[Edges]  # a tuple, or compact rows built into tuples on first access
    accepting: np.ndarray  # bool (n_states,)
    initial: int = 0
    space: GuardSpace = SPACE

    @property
    def n_states(self) -> int:
        return len(self.edges)

    @property
    def n_edges(self) -> int:
        if isinstance(self.edges, LAZY):
            return self.edges.n_edges
        return sum(len(e) for e in self.edges)

    def step(self, q: int, letter: Letter) -> int:
        """The successor of ``q`` on one letter."""
        for target, guard in self.edges[q]:
            if self.space.evaluate(guard, [letter])[0]:
                return target
        raise ValueError("incomplete symbolic DFA")

    def accepts(self, word: Sequence[Letter]) -> bool:
        q = self.initial
        for x in word:
            q = self.step(q, frozenset(x))
        return bool(word) and bool(self.accepting[q])

    def same_as(self, other: SymbolicDFA) -> bool:
        """Structural identity (numbering, guards, acceptance): for minimal canonical DFAs of
        one guard space, the same language."""
        same = (self.space is other.space and self.initial == other.initial
                and np.array_equal(self.accepting, other.accepting)
                and len(self.edges) == len(other.edges))
        if same and (_on_diagrams(self) or _on_diagrams(other)):
            # the order of a state's edges follows from its moves (their least letters)
            mine, theirs = (diagrams.of_edges(x.edges, x.atoms, x.space) for x in (self, other))
            return diagrams.same_moves(mine, theirs, self.space)
        return same and all(_edge_keys(a) == _edge_keys(b)
                            for a, b in zip(self.edges, other.edges, strict=True))

    def is_empty(self) -> bool:
        """No non-empty word is accepted (every state is reachable, the initial rejects)."""
        return not bool(self.accepting.any())

    # -- a letter view for algorithms written for explicit DFAs (shortest words, tables) --

    @cached_property
    def alphabet(self) -> tuple[Letter, ...]:
        """Representative letters: the least letter of every guard, in canonical order. Each
        edge is taken by one of them, so reachability and shortest words are as over Σ."""
        if _on_diagrams(self):
            letters = set(diagrams.least_letters(self.edges.diagrams))
        else:
            letters = {frozenset(self.space.min_letter(g)) for e in self.edges for _, g in e}
        return tuple(sorted(letters, key=letter_sort_key))

    @cached_property
    def delta(self) -> np.ndarray:
        """``delta[q, i]``: the successor on ``alphabet[i]`` (the representative view)."""
        return explicit_table(self, self.alphabet)


def _edge_keys(edges: Edges) -> tuple[tuple[int, int], ...]:
    return tuple((t, int(g)) for t, g in edges)


def explicit_table(d: SymbolicDFA, letters: Sequence[Letter]) -> np.ndarray:
    """The transition table of ``d`` over explicit letters (int32, one column per letter)."""
    names = set(d.atoms) | {a for x in letters for a in x}
    if _on_diagrams(d):
        names |= set(d.edges.diagrams.atoms)
    else:
        for edges in d.edges:
            for _, guard in edges:
                names |= d.space.support(guard)
    col = {a: i for i, a in enumerate(sorted(names))}
    bits = np.zeros((len(letters), len(col)), dtype=bool)
    for i, x in enumerate(letters):
        bits[i, [col[a] for a in x]] = True
    if isinstance(d.edges, diagrams.DiagramEdges):
        return diagrams.table(d.edges.diagrams, bits, col)
    delta = np.full((d.n_states, len(letters)), -1, dtype=np.int32)
    for q, edges in enumerate(d.edges):
        for target, guard in edges:
            delta[q, d.space.evaluate_bits(guard, bits, col)] = target
    if (delta < 0).any():
        raise ValueError("incomplete symbolic DFA")
    return delta


def to_explicit(d: SymbolicDFA, alphabet: Sequence[Letter]) -> DFA:
    """The minimal explicit DFA of the same language over the given letters."""
    alphabet = tuple(frozenset(x) for x in alphabet)
    delta = explicit_table(d, alphabet)
    if not alphabet:
        delta = np.zeros((d.n_states, 0), np.int32)
    return minimize(DFA(alphabet, delta, d.accepting.copy(), d.initial))


def from_explicit(d: DFA, atoms: Sequence[str], space: GuardSpace = SPACE) -> SymbolicDFA:
    """The symbolic DFA of an explicit DFA over the powerset of ``atoms`` (all letters)."""
    atoms = tuple(sorted(atoms))
    cube = [space.letter(x, atoms) for x in d.alphabet]
    edges = []
    for q in range(d.n_states):
        by_target: dict[int, Guard] = {}
        for i, r in enumerate(d.delta[q].tolist()):
            by_target[r] = by_target[r] | cube[i] if r in by_target else cube[i]
        edges.append(tuple(by_target.items()))
    return minimize_symbolic(atoms, edges, d.accepting.astype(np.int64), d.initial, space,
                             d.accepting)


# --------------------------------------------------------------------------------------------
# Moore minimisation with canonical numbering
# --------------------------------------------------------------------------------------------


def _dense(keys: Sequence[Hashable]) -> tuple[np.ndarray, int]:
    ids: dict[Hashable, int] = {}
    out = np.fromiter((ids.setdefault(k, len(ids)) for k in keys), np.int64, len(keys))
    return out, len(ids)


def _merged(edges: Edges, block_of: list[int], space: GuardSpace) -> dict[int, Guard]:
    out: dict[int, Guard] = {}
    for t, g in edges:
        b = block_of[t]
        out[b] = space.disjoin(out[b], g) if b in out else g
    return out


def _merged_keyed(edges: Edges, keys: Sequence[tuple[int, int]], block_of: list[int]
                  ) -> dict[int, tuple[tuple[int, int], Guard]]:
    """Per target block: the least letter key and the union of the guards into it."""
    out: dict[int, tuple[tuple[int, int], Guard]] = {}
    for (t, g), k in zip(edges, keys, strict=True):
        b = block_of[t]
        got = out.get(b)
        out[b] = (k, g) if got is None else (min(got[0], k), got[1] | g)
    return out


def moore_blocks(edges: Sequence[Edges], output: Sequence[Hashable],
                 space: GuardSpace | None = None) -> np.ndarray:
    """Coarsest partition refining ``output`` and stable under every letter.

    Signature refinement with a worklist: a state's signature (its block, and per target
    block the union of the guards into it) is recomputed only when one of its targets
    changed block, so the guard unions are paid per change, not per state and round. A
    block that splits keeps its id for the part that is largest (first on ties). With the
    guards' ``space``, automata of ``VECTORISED_FROM`` edges or more are refined all states
    at once instead (``prefc.logic.partition``): the same partition, other block ids."""
    block, count = _dense(list(output))
    n = len(edges)
    if count == n:
        return block
    if space is not None and sum(len(e) for e in edges) >= VECTORISED_FROM:
        return exact_blocks(FlatEdges(edges, space), block)
    block_of = block.tolist()
    preds: list[list[int]] = [[] for _ in range(n)]
    for q, e in enumerate(edges):
        for t, _ in e:
            preds[t].append(q)
    members: list[list[int]] = [[] for _ in range(count)]
    for q, b in enumerate(block_of):
        members[b].append(q)
    sig: list[frozenset | None] = [None] * n
    dirty = set(range(n))
    while dirty:
        touched = set()
        for q in dirty:
            merged: dict[int, object] = {}
            for t, g in edges[q]:
                b = block_of[t]
                merged[b] = merged[b] | g if b in merged else g
            sig[q] = frozenset((b, int(g)) for b, g in merged.items())
            touched.add(block_of[q])
        dirty = set()
        for b in sorted(touched):
            groups: dict[frozenset, list[int]] = {}
            for q in members[b]:
                groups.setdefault(sig[q], []).append(q)  # type: ignore[arg-type]
            if len(groups) < 2:
                continue
            parts = sorted(groups.values(), key=len, reverse=True)
            members[b] = parts[0]
            for part in parts[1:]:
                new_id = len(members)
                members.append(part)
                for q in part:
                    block_of[q] = new_id
                    dirty.update(preds[q])
    return np.asarray(block_of, dtype=np.int64)


def canonical_quotient(
    edges: Sequence[Edges], block: np.ndarray, initial: int, space: GuardSpace,
    canonical: bool = True, letter_keys: Sequence[Sequence[tuple[int, int]]] | None = None,
) -> tuple[list[Edges], np.ndarray]:
    """Quotient by ``block`` in canonical BFS order (a state's targets in the order of their
    least letters; with ``canonical=False`` in edge order, cheaper, for intermediate
    automata); returns the edges and, per new state, one original state it stands for.
    ``letter_keys``: the least-letter key (``GuardSpace.letter_key``) of every edge, when
    known (a union's is the least of its parts')."""
    n_blocks = int(block.max()) + 1 if len(block) else 0
    rep = np.full(n_blocks, -1, dtype=np.int64)
    present, first = np.unique(block, return_index=True)
    rep[present] = first  # the first member of each block
    rep_of = rep.tolist()
    block_of = block.tolist()
    new_id = [-1] * n_blocks
    order: list[int] = [block_of[initial]]
    new_id[order[0]] = 0
    out_edges: list[tuple[tuple[int, Guard], ...]] = []
    head = 0
    while head < len(order):
        b = order[head]
        head += 1
        r = rep_of[b]
        if letter_keys is not None and canonical:
            keyed = sorted(_merged_keyed(edges[r], letter_keys[r], block_of).items(),
                           key=lambda item: item[1][0])
            merged = [(tb, g) for tb, (_, g) in keyed]
        else:
            merged = list(_merged(edges[r], block_of, space).items())
            if canonical:
                merged.sort(key=lambda item: space.letter_key(item[1]))
        row = []
        for target_block, g in merged:
            got = new_id[target_block]
            if got < 0:
                got = new_id[target_block] = len(order)
                order.append(target_block)
            row.append((got, g))
        out_edges.append(tuple(row))
    reps = rep[np.asarray(order, dtype=np.int64)]
    return out_edges, reps


def minimize_symbolic(
    atoms: Sequence[str], edges: Sequence[Edges], output: Sequence[Hashable], initial: int,
    space: GuardSpace = SPACE, accepting: np.ndarray | None = None, canonical: bool = True,
    letter_keys: Sequence[Sequence[tuple[int, int]]] | None = None,
) -> SymbolicDFA:
    """Minimal Moore machine on ``output`` as a symbolic DFA (``accepting`` per original
    state, default: ``output`` itself as bools), reachable part, canonically numbered
    (unless ``canonical=False``: see ``canonical_quotient``, also for ``letter_keys``)."""
    block = moore_blocks(edges, output, space)
    new_edges, reps = canonical_quotient(edges, block, initial, space, canonical,
                                         letter_keys)
    acc = np.asarray(output if accepting is None else accepting)[reps].astype(bool)
    return SymbolicDFA(tuple(sorted(atoms)), tuple(new_edges), acc, 0, space)


def minimize_dfa(d: SymbolicDFA) -> SymbolicDFA:
    return minimize_symbolic(d.atoms, d.edges, d.accepting.tolist(), d.initial, d.space)


# --------------------------------------------------------------------------------------------
# Products and Boolean operations
# --------------------------------------------------------------------------------------------


def sinks(d: SymbolicDFA, accepting: bool) -> frozenset[int]:
    """States that loop on every letter with the given acceptance (a minimal DFA has at
    most one of each)."""
    if isinstance(d.edges, LAZY):
        return d.edges.sinks(d.accepting, accepting)
    return frozenset(q for q, e in enumerate(d.edges)
                     if len(e) == 1 and e[0][0] == q and bool(d.accepting[q]) == accepting)


class ProductTooLarge(Exception):
    """A product outgrew its ``max_states``: at least ``size`` states."""

    def __init__(self, size: int):
        super().__init__(f"at least {size:,} product states")
        self.size = size


def product_reach_symbolic(
    dfas: Sequence[SymbolicDFA], absorbing: Sequence[frozenset[int]] | None = None,
    ordered: bool = False, max_states: int | None = None,
) -> tuple[np.ndarray, list[Edges]]:
    """The reachable synchronous product: component states per product state (0 initial)
    and the guarded edges (guards conjoined, empty ones dropped).

    ``absorbing[i]``: states of the i-th DFA that decide the product (a rejecting sink of
    a conjunct, an accepting one of a disjunct): every product state with one of them is
    one state, entered as soon as a component enters it, without enumerating the others'
    moves (early emptiness / universality). ``ordered``: the product's edges will be sorted
    by least letters (see ``GuardSpace.conjoin_disjoint``). With ``max_states`` (and no
    ``absorbing``), ProductTooLarge is raised as soon as more states than that are known,
    or one state's moves already lead to more distinct tuples."""
    space = dfas[0].space
    start = tuple(d.initial for d in dfas)
    index = {start: 0}
    states = [start]
    out: list[Edges] = []
    head = 0
    false = space.false
    stop = list(absorbing) if absorbing is not None else [frozenset()] * len(dfas)
    sink = -1  # the product state of every absorbed tuple, once reached
    seen_atoms: set[str] = set()
    disjoint = True
    for d in dfas:
        disjoint = disjoint and seen_atoms.isdisjoint(d.atoms)
        seen_atoms |= set(d.atoms)
    conjoin = space.conjoin_disjoint if disjoint and ordered else (lambda g, h: g & h)
    limit = max_states if max_states is not None and absorbing is None else None
    budget = current_limits()
    n_edges = 0
    while head < len(states):
        if limit is not None and len(states) > limit:
            raise ProductTooLarge(len(states))
        budget.check(len(states), n_edges)
        comp = states[head]
        head += 1
        if head - 1 == sink:
            out.append(((sink, space.true),))
            continue
        combos: list[tuple[Guard, tuple[int, ...]]] = [(space.true, ())]
        to_sink = false
        for d, q, ends in zip(dfas, comp, stop, strict=True):
            nxt = []
            for g, tup in combos:
                for t, h in d.edges[q]:
                    gh = conjoin(g, h)
                    if gh != false:
                        if t in ends:
                            to_sink = to_sink | gh
                        else:
                            nxt.append((gh, (*tup, t)))
            combos = nxt
            if limit is not None and len(combos) > limit:
                # each distinct partial tuple extends to a product state (the DFAs are
                # complete), so this many already exceed the limit
                distinct = len({tup for _, tup in combos})
                if distinct > limit:
                    raise ProductTooLarge(distinct)
        row = []
        if to_sink != false:
            if sink < 0:
                sink = len(states)
                states.append(next(tuple(d.initial if j != i else min(stop[i])
                                         for j, d in enumerate(dfas))
                                   for i in range(len(dfas)) if stop[i]))
            combos.append((to_sink, ()))
        for g, tup in combos:
            got = sink if not tup else index.get(tup)
            if got is None:
                got = len(states)
                index[tup] = got
                states.append(tup)
            row.append((got, g))
        out.append(tuple(row))
        n_edges += len(row)
    budget.check(len(states), n_edges)
    comps = np.asarray(states, dtype=np.int64).reshape(len(states), len(dfas))
    return comps, out


def combine(dfas: Sequence[SymbolicDFA], op: Callable[[np.ndarray], np.ndarray],
            canonical: bool = True, deciding: bool | None = None) -> SymbolicDFA:
    """The minimal DFA accepting where ``op`` of the component acceptance (a bool matrix,
    one column per DFA) holds; the empty word stays rejected. ``deciding``: the acceptance
    of a component's sink that decides ``op`` (False for a conjunction, True for a
    disjunction; see ``product_reach_symbolic``)."""
    space = dfas[0].space
    letter_keys = None
    if len(dfas) == 2:
        a, b = dfas
        if _on_diagrams(a) or _on_diagrams(b) or _wide(a, b):
            got = _diagram_combine(a, b, op, deciding)
            if got is not None:
                return got
        if a.n_edges * b.n_edges >= FLAT_FROM:
            got = _cube_combine(a, b, op, deciding, canonical)
            if got is not None:
                return got
        stop_a, stop_b = ((sinks(a, deciding), sinks(b, deciding)) if deciding is not None
                          else (frozenset(), frozenset()))
        disjoint = set(a.atoms).isdisjoint(b.atoms)
        if a.n_edges * b.n_edges >= FLAT_FROM:
            got = _flat_combine(a, b, op, stop_a, stop_b, canonical)
            if got is not None:
                return got
        comps, edges, letter_keys = pair_product(
            a.edges, a.initial, b.edges, b.initial, stop_a, stop_b, space, disjoint,
            with_keys=canonical and disjoint)
    else:
        absorbing = None if deciding is None else [sinks(d, deciding) for d in dfas]
        comps, edges = product_reach_symbolic(dfas, absorbing, ordered=canonical)
    acc_cols = np.stack([d.accepting[comps[:, i]] for i, d in enumerate(dfas)], axis=1)
    acc = np.asarray(op(acc_cols), dtype=bool)
    # a fresh initial state for the empty word (the product's may be re-entered)
    edges.append(edges[0])
    if letter_keys is not None:
        letter_keys.append(letter_keys[0])
    acc = np.concatenate([acc, [False]])
    atoms = sorted({a for d in dfas for a in d.atoms})
    return minimize_symbolic(atoms, edges, acc.tolist(), len(edges) - 1, space,
                             canonical=canonical, letter_keys=letter_keys)


def _cube_form(d: SymbolicDFA) -> cubes.CubeEdges | None:
    if isinstance(d.edges, cubes.LazyEdges):
        return d.edges.cubes
    return cubes.from_guards(d.edges, d.atoms, d.space)


def _cube_count(d: SymbolicDFA) -> int:
    if isinstance(d.edges, cubes.LazyEdges):
        return len(d.edges.cubes.src)
    return cubes.cube_count(d.edges, d.space)


def _cube_combine(a: SymbolicDFA, b: SymbolicDFA, op: Callable[[np.ndarray], np.ndarray],
                  deciding: bool | None, canonical: bool) -> SymbolicDFA | None:
    """``combine`` of two large DFAs on compact rows: one per pair of edges over disjoint
    atoms (``prefc.logic.cube_pairs``), else one per pair of cubes (``prefc.logic.cubes``);
    None over more than ``CUBES_UP_TO`` atoms, too many state pairs or where BDDs pay."""
    atoms = tuple(sorted(set(a.atoms) | set(b.atoms)))
    shared = len(set(a.atoms) & set(b.atoms))
    if (len(atoms) > CUBES_UP_TO or a.n_states * b.n_states > cubes.MAX_PAIRS
            or shared > CUBES_SHARED * len(atoms)):
        return None
    if shared and _cube_count(a) * _cube_count(b) > CUBES_PER_EDGE * a.n_edges * b.n_edges:
        return None  # guards of many cubes: fewer BDD conjunctions than row pairs
    ca, cb = _cube_form(a), _cube_form(b)
    if ca is None or cb is None:
        return None
    stop_a, stop_b = ((sinks(a, deciding), sinks(b, deciding)) if deciding is not None
                      else (frozenset(), frozenset()))
    p = (cube_pairs.pair_product if not shared else cubes.product)(
        ca, cb, a.initial, b.initial, stop_a, stop_b, atoms)
    if p is None:
        return None
    acc_cols = np.stack([a.accepting[p.comps[:, 0]], b.accepting[p.comps[:, 1]]], axis=1)
    acc = np.concatenate([np.asarray(op(acc_cols), dtype=bool), [False]])
    n = len(p.comps)
    of0 = np.flatnonzero(p.src == 0)  # a fresh initial state for the empty word
    src = np.r_[p.src, np.full(len(of0), n, dtype=np.int64)]
    if isinstance(p, cube_pairs.PairProduct):
        tgt, ea, eb = (np.r_[x, x[of0]] for x in (p.tgt, p.ea, p.eb))
        q, reps = cube_pairs.minimal_pairs(n + 1, p, src, tgt, ea, eb, acc, n, atoms,
                                           canonical, a.edges, b.edges)
    else:
        tgt, pos, neg = (np.r_[x, x[of0]] for x in (p.tgt, p.pos, p.neg))
        q, reps = cubes.minimal(n + 1, src, tgt, pos, neg, acc, n, atoms, canonical)
    return SymbolicDFA(atoms, cubes.LazyEdges(q, a.space), acc[reps], 0, a.space)


def _wide(a: SymbolicDFA, b: SymbolicDFA) -> bool:
    ea, eb = a.n_edges, b.n_edges
    return ea * eb >= FLAT_FROM and ea * eb >= DIAGRAMS_DEGREE * a.n_states * b.n_states


def _on_diagrams(d: SymbolicDFA) -> bool:
    return isinstance(d.edges, diagrams.DiagramEdges)


def _diagram_combine(a: SymbolicDFA, b: SymbolicDFA, op: Callable[[np.ndarray], np.ndarray],
                     deciding: bool | None) -> SymbolicDFA | None:
    """``combine`` of two DFAs on shared diagrams (``prefc.logic.diagram_product``); None
    over more than ``diagrams.KEY_ATOMS`` atoms or too many state pairs."""
    atoms = tuple(sorted(set(a.atoms) | set(b.atoms)))
    if (len(atoms) > diagrams.KEY_ATOMS
            or a.n_states * b.n_states > diagram_product.MAX_PAIRS):
        return None
    da, db = (diagrams.of_edges(x.edges, x.atoms, x.space) for x in (a, b))
    stop_a, stop_b = ((sinks(a, deciding), sinks(b, deciding)) if deciding is not None
                      else (frozenset(), frozenset()))
    p = diagram_product.product(da, db, a.initial, b.initial, stop_a, stop_b,
                                diagrams.ordered(atoms, a.space))
    if p is None:
        return None
    diagram_product.held_to_limits(p.diagrams)  # the product, before it is minimised
    acc_cols = np.stack([a.accepting[p.comps[:, 0]], b.accepting[p.comps[:, 1]]], axis=1)
    return _minimal_on_diagrams(p.diagrams, np.asarray(op(acc_cols), dtype=bool), 0, atoms,
                                a.space)


def _minimal_on_diagrams(d: diagrams.Diagrams, accepting: np.ndarray, initial: int,
                         atoms: tuple[str, ...], space: GuardSpace) -> SymbolicDFA:
    """The minimal DFA of ``d`` read from a fresh initial state with the moves of
    ``initial`` (for the empty word, as ``combine`` and ``complement`` do)."""
    n = d.n_states
    fresh = diagrams.Diagrams(d.atoms, d.level, d.lo, d.hi, np.r_[d.roots, d.roots[initial]])
    acc = np.concatenate([accepting, [False]])
    q, reps, n_edges = diagram_product.minimal(fresh, acc, n)
    return SymbolicDFA(atoms, diagrams.DiagramEdges(q, space, n_edges), acc[reps], 0, space)


def _flat_combine(a: SymbolicDFA, b: SymbolicDFA, op: Callable[[np.ndarray], np.ndarray],
                  stop_a: frozenset[int], stop_b: frozenset[int], canonical: bool
                  ) -> SymbolicDFA | None:
    """``combine`` of two large DFAs on edge arrays (``prefc.logic.flat_product``)."""
    p = flat_product(a.edges, a.initial, b.edges, b.initial, stop_a, stop_b, a.space,
                     a.atoms, b.atoms, with_keys=canonical)
    if p is None:
        return None
    acc_cols = np.stack([a.accepting[p.comps[:, 0]], b.accepting[p.comps[:, 1]]], axis=1)
    acc = np.concatenate([np.asarray(op(acc_cols), dtype=bool), [False]])
    n = len(p.comps)
    src, tgt, guards, keys = with_fresh_initial(p)
    edges, reps = flat_minimal(n + 1, src, tgt, guards, keys, acc, n, a.space, canonical)
    atoms = tuple(sorted(set(a.atoms) | set(b.atoms)))
    return SymbolicDFA(atoms, tuple(edges), acc[reps], 0, a.space)


def intersection(a: SymbolicDFA, b: SymbolicDFA, canonical: bool = True) -> SymbolicDFA:
    return combine([a, b], lambda m: m.all(axis=1), canonical, deciding=False)


def union(a: SymbolicDFA, b: SymbolicDFA, canonical: bool = True) -> SymbolicDFA:
    return combine([a, b], lambda m: m.any(axis=1), canonical, deciding=True)


def iff(a: SymbolicDFA, b: SymbolicDFA, canonical: bool = True) -> SymbolicDFA:
    """Non-empty words accepted by both or by neither."""
    return combine([a, b], lambda m: m[:, 0] == m[:, 1], canonical)


def complement(d: SymbolicDFA, canonical: bool = True) -> SymbolicDFA:
    """Σ⁺ minus the language (a fresh initial state that no word re-enters)."""
    if _on_diagrams(d):
        return _minimal_on_diagrams(d.edges.diagrams, ~d.accepting, d.initial, d.atoms,
                                    d.space)
    n = d.n_states
    edges = [*d.edges, d.edges[d.initial]]
    acc = np.concatenate([~d.accepting, [False]])
    return minimize_symbolic(d.atoms, edges, acc.tolist(), n, d.space, canonical=canonical)


def equivalent(a: SymbolicDFA, b: SymbolicDFA) -> bool:
    """Same language on non-empty words, decided on the reachable product of the two."""
    comps, edges = product_reach_symbolic([a, b])
    differ = a.accepting[comps[:, 0]] != b.accepting[comps[:, 1]]
    reentered = any(t == 0 for e in edges for t, _ in e)
    if not reentered:
        differ[0] = False  # the empty word
    return not bool(differ.any())
