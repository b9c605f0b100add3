"""Preference DFA (Definition 9, Algorithm 1 of the paper; DESIGN.md §4–5).

The dataclass below is the interface later stages read; ``build_pdfa`` constructs it from one
DFA per (merged) goal and the partial order ``geq`` on the goals:

1. the reachable part of the synchronous product (BFS, vectorised over letters);
2. Moore minimisation with output = the set of goals accepted (so the node is determined);
3. the relation Z between the accepted sets by the chosen semantics, its SCCs = the nodes,
   restricted to states reached by a non-empty word (others get node -1);
4. node edges (worse, better): the transitively closed relation between distinct nodes;
   nodes numbered topologically from best to worst, ties by their sorted MP sets.

Sets of goals are handled as rows of a bool matrix so that the relation is computed with a few
matrix products however many states there are.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

from prefc.base.choices import DEFAULT_SEMANTICS, MAX_PREFERENCE_NODES, Semantics
from prefc.base.graphs import transitive_closure
from prefc.logic.alphabet import Letter
from prefc.logic.budget import EDGES_PER_STATE, TranslationTooLarge, translation_limits
from prefc.logic.dfa import DFA, bfs_order, moore_minimize, product_reach

if TYPE_CHECKING:  # the symbolic alphabet (and `dd`) is imported only when used
    from prefc.logic.symbolic import Edges, SymbolicDFA

GoalSet = frozenset[int]


@dataclass(frozen=True)
class GoalInfo:
    name: str  # after merging: the first member's name, or e.g. "p1|p2"; "completion" if added
    formula: str  # fully parenthesised LTLf text
    members: tuple[str, ...]  # declared goals merged into this one


class PdfaTooLarge(Exception):
    """The PDFA outgrew a limit: ``what`` ("states", "edges" or "goal sets") reached
    ``size``."""

    def __init__(self, what: str, size: int, limit: int):
        super().__init__(f"{what}: more than {limit:,} (stopped at {size:,})")
        self.what, self.size, self.limit = what, size, limit


@dataclass
class PDFA:
    atoms: tuple[str, ...]
    alphabet: tuple[Letter, ...]
    goals: tuple[GoalInfo, ...]
    delta: np.ndarray  # int32 (n_states, n_letters)
    initial: int
    accepts: tuple[frozenset[int], ...]  # per state: indices of goals satisfied there
    node_of: np.ndarray  # int32 (n_states,): preference-graph node; -1: no non-empty word
    nodes: tuple[frozenset[frozenset[int]], ...]  # per node: the MP sets of its states
    edges: tuple[tuple[int, int], ...]  # (worse, better), full relation, no self-loops
    semantics: str = DEFAULT_SEMANTICS  # the comparison semantics the nodes were built with
    # symbolic alphabet (the powerset of ``atoms``): per state its (target, guard) edges;
    # then ``alphabet`` is empty and ``delta`` has no columns
    guards: tuple[Edges, ...] | None = None

    @property
    def n_states(self) -> int:
        return int(self.delta.shape[0])

    @property
    def n_nodes(self) -> int:
        return len(self.nodes)

    def run(self, word: Sequence[int]) -> int:
        """The state reached by a word of letter indices."""
        q = self.initial
        for a in word:
            q = int(self.delta[q, a])
        return q

    def better_or_equal(self, u: int, v: int) -> bool:
        """Node ``u`` is reachable from node ``v`` in the preference graph (u ⪰ v)."""
        return u == v or (v, u) in set(self.edges)


# --------------------------------------------------------------------------------------------
# Most-preferred outcomes and the six comparison semantics
# --------------------------------------------------------------------------------------------


def most_preferred(x: GoalSet, geq: np.ndarray) -> GoalSet:
    """MP(X) = {φ ∈ X | no φ' ∈ X with φ' ▷ φ} (strict preference)."""
    return frozenset(i for i in x if not any(geq[j, i] and not geq[i, j] for j in x))


def _bottom_rule(w1: GoalSet, w2: GoalSet) -> bool | None:
    """The empty set is below every non-empty set and indifferent to itself (as prefltlf2pdfa)."""
    if not w1:
        return not w2
    if not w2:
        return True
    return None


def sem_ae(w1: GoalSet, w2: GoalSet, geq: np.ndarray) -> bool:
    """Forall-exists on the satisfied sets: every φ ∈ w1 is ⪰ some φ' ∈ w2.

    With a ▷ b and c incomparable: {a} ⪰ {b, c} holds, {a, c} ⪰ {b} does not.
    """
    rule = _bottom_rule(w1, w2)
    if rule is not None:
        return rule
    return all(any(geq[a, b] for b in w2) for a in w1)


def sem_ea(w1: GoalSet, w2: GoalSet, geq: np.ndarray) -> bool:
    """Exists-forall on the satisfied sets: every φ' ∈ w2 is ⪯ some φ ∈ w1.

    With a ▷ b and c incomparable: {a, c} ⪰ {b} holds, {a} ⪰ {b, c} does not.
    """
    rule = _bottom_rule(w1, w2)
    if rule is not None:
        return rule
    return all(any(geq[a, b] for a in w1) for b in w2)


def sem_aa(w1: GoalSet, w2: GoalSet, geq: np.ndarray) -> bool:
    """Forall-forall on the satisfied sets: w1 = w2, or every φ ∈ w1 is ⪰ every φ' ∈ w2.

    With a ▷ b and c incomparable: {a} ⪰ {b} holds, {a} ⪰ {b, c} does not (a ⋡ c).
    """
    if w1 == w2:
        return True
    rule = _bottom_rule(w1, w2)
    if rule is not None:
        return rule
    return all(geq[a, b] for a in w1 for b in w2)


def sem_max_ae(w1: GoalSet, w2: GoalSet, geq: np.ndarray) -> bool:
    """Definition 8: every φ ∈ MP(w1) is ⪰ some φ' ∈ MP(w2) (the default).

    With a ▷ b and c incomparable: {a, b} ⪰ {b} holds (MP = {a}), {c} ⪰ {a} does not.
    """
    return sem_ae(most_preferred(w1, geq), most_preferred(w2, geq), geq)


def sem_max_ea(w1: GoalSet, w2: GoalSet, geq: np.ndarray) -> bool:
    """Exists-forall on the MP sets: every φ' ∈ MP(w2) is ⪯ some φ ∈ MP(w1).

    With a ▷ b and c incomparable: {a, c} ⪰ {b} holds, {a} ⪰ {b, c} does not.
    """
    return sem_ea(most_preferred(w1, geq), most_preferred(w2, geq), geq)


def sem_max_aa(w1: GoalSet, w2: GoalSet, geq: np.ndarray) -> bool:
    """Forall-forall on the MP sets: MP(w1) = MP(w2), or each of MP(w1) ⪰ each of MP(w2).

    With a ▷ b and c incomparable: {a, b} ⪰ {b} holds (MP = {a}), {a} ⪰ {b, c} does not.
    """
    return sem_aa(most_preferred(w1, geq), most_preferred(w2, geq), geq)


SEMANTICS: dict[str, Callable[[GoalSet, GoalSet, np.ndarray], bool]] = {
    Semantics.MAX_AE: sem_max_ae,
    Semantics.MAX_EA: sem_max_ea,
    Semantics.MAX_AA: sem_max_aa,
    Semantics.AE: sem_ae,
    Semantics.EA: sem_ea,
    Semantics.AA: sem_aa,
}


def mp_rows(sets: np.ndarray, geq: np.ndarray) -> np.ndarray:
    """Row-wise MP of a bool matrix of goal sets (one set per row)."""
    strict = (geq & ~geq.T).astype(np.int64)
    dominated = (sets.astype(np.int64) @ strict) > 0
    return sets & ~dominated


def relation_matrix(sets: np.ndarray, geq: np.ndarray, semantics: str) -> np.ndarray:
    """``R[i, j]``: set i ⪰ set j under ``semantics``; vectorised form of ``SEMANTICS``."""
    if semantics not in SEMANTICS:
        raise ValueError(f"unknown semantics {semantics!r}; one of {', '.join(SEMANTICS)}")
    g = geq.astype(bool)
    s = mp_rows(sets.astype(bool), g) if semantics.startswith("Max") else sets.astype(bool)
    si = s.astype(np.int64)
    base = semantics.removeprefix("Max")
    if base == "AE":  # no a ∈ X1 that is above nothing of X2
        above_some = (si @ g.T.astype(np.int64)) > 0  # [x2, a]: a ⪰ some b ∈ X2
        core = (si @ (~above_some).T.astype(np.int64)) == 0
    elif base == "EA":  # no b ∈ X2 that is below nothing of X1
        below_some = (si @ g.astype(np.int64)) > 0  # [x1, b]: some a ∈ X1 with a ⪰ b
        core = ((~below_some).astype(np.int64) @ si.T) == 0
    else:  # AA: no pair a ∈ X1, b ∈ X2 with a ⋡ b
        core = (si @ (~g).astype(np.int64) @ si.T) == 0
    empty = ~s.any(axis=1)
    rel = np.where(empty[:, None], empty[None, :], np.where(empty[None, :], True, core))
    if base == "AA":
        rel |= (s[:, None, :] == s[None, :, :]).all(axis=2)
    return rel


# --------------------------------------------------------------------------------------------
# Construction
# --------------------------------------------------------------------------------------------


def _set_key(rows: np.ndarray) -> tuple[tuple[int, ...], ...]:
    return tuple(sorted(tuple(np.flatnonzero(r).tolist()) for r in rows))


def build_pdfa(
    goal_dfas: Sequence[DFA],
    geq: np.ndarray,
    goals: Sequence[GoalInfo],
    atoms: Sequence[str],
    semantics: str = DEFAULT_SEMANTICS,
    max_states: int | None = None,
) -> PDFA:
    """The minimal PDFA of the preference ``geq`` (geq[i, j]: goal i ⪰ goal j) over the goals.

    Raises PdfaTooLarge when the product of the goal DFAs has more than ``max_states`` states
    or the preference graph more than MAX_PREFERENCE_NODES distinct goal sets."""
    if goal_dfas and not isinstance(goal_dfas[0], DFA):  # a SymbolicDFA
        return build_pdfa_guards(goal_dfas, geq, goals, atoms, semantics,  # type: ignore[arg-type]
                                 max_states)
    if semantics not in SEMANTICS:
        raise ValueError(f"unknown semantics {semantics!r}; one of {', '.join(SEMANTICS)}")
    k = len(goal_dfas)
    if k == 0 or len(goals) != k:
        raise ValueError("one DFA per goal is needed, and at least one goal")
    geq = np.asarray(geq, dtype=bool)
    if geq.shape != (k, k):
        raise ValueError(f"geq must be {k}x{k}")
    alphabet = goal_dfas[0].alphabet
    if any(d.alphabet != alphabet for d in goal_dfas):
        raise ValueError("all goal DFAs must share one alphabet (same letters, same order)")
    if not np.diag(geq).all():
        raise ValueError("geq must be reflexive")

    reached = 0

    def over_budget(layer: np.ndarray) -> bool:
        nonlocal reached
        reached += layer.shape[0]
        return max_states is not None and reached > max_states

    comps, delta = product_reach([d.delta for d in goal_dfas], [d.initial for d in goal_dfas],
                                 stop=over_budget)
    if delta is None:
        raise PdfaTooLarge("states", reached, max_states or 0)
    acc = np.stack([d.accepting[comps[:, i]] for i, d in enumerate(goal_dfas)], axis=1)
    acc_class = np.unique(acc, axis=0, return_inverse=True)[1].reshape(-1)
    delta, init, rep, _ = moore_minimize(delta, acc_class, 0)
    acc = acc[rep]  # (n_states, k) after minimisation
    return _with_preference_graph(
        delta, init, acc, geq, tuple(goals), tuple(atoms), alphabet, semantics
    )


def _with_preference_graph(
    delta: np.ndarray,
    init: int,
    acc: np.ndarray,
    geq: np.ndarray,
    goals: tuple[GoalInfo, ...],
    atoms: tuple[str, ...],
    alphabet: tuple[Letter, ...],
    semantics: str,
    reached: np.ndarray | None = None,
) -> PDFA:
    n = delta.shape[0]
    if reached is None:
        reached = np.zeros(n, dtype=bool)
        reached[delta.ravel()] = True  # all states are reachable: "in the image" = non-empty word
    mp = mp_rows(acc, geq)
    sem_input = mp if semantics.startswith("Max") else acc
    node_of = np.full(n, -1, dtype=np.int32)
    if not reached.any():
        return PDFA(atoms, alphabet, goals, delta.astype(np.int32), init,
                    tuple(frozenset(np.flatnonzero(r).tolist()) for r in acc),
                    node_of, (), (), semantics)
    keys, key_of = np.unique(sem_input[reached], axis=0, return_inverse=True)
    if keys.shape[0] > MAX_PREFERENCE_NODES:
        raise PdfaTooLarge("goal sets", keys.shape[0], MAX_PREFERENCE_NODES)
    key_of = key_of.reshape(-1)
    rel = relation_matrix(keys, geq, semantics)  # rel[i, j]: key i ⪰ key j
    # graph worse -> better: edge j -> i when i ⪰ j
    n_comp, comp = connected_components(csr_matrix(rel.T), directed=True, connection="strong")
    cond = np.zeros((n_comp, n_comp), dtype=bool)
    ii, jj = np.nonzero(rel.T)
    cond[comp[ii], comp[jj]] = True  # cond[worse, better]
    closure = transitive_closure(cond)
    np.fill_diagonal(closure, False)

    # canonical node order: best first (fewer strictly better nodes), ties by sorted MP sets
    reached_idx = np.flatnonzero(reached)
    comp_of_state = comp[key_of]
    # the reached states of each component: one sort, not a scan per component
    by_comp = np.argsort(comp_of_state, kind="stable")
    bounds = np.searchsorted(comp_of_state[by_comp], np.arange(n_comp + 1))
    members = [reached_idx[by_comp[bounds[c]:bounds[c + 1]]] for c in range(n_comp)]
    better = closure.sum(axis=1)
    mp_sets = [np.unique(mp[m], axis=0) for m in members]
    sort_keys = [(int(better[c]), _set_key(mp_sets[c]), _set_key(np.unique(acc[m], axis=0)))
                 for c, m in enumerate(members)]
    order = sorted(range(n_comp), key=lambda c: sort_keys[c])
    node_id = np.empty(n_comp, dtype=np.int64)
    node_id[order] = np.arange(n_comp)
    node_of[reached_idx] = node_id[comp_of_state]

    nodes = [frozenset(frozenset(np.flatnonzero(r).tolist()) for r in mp_sets[c])
             for c in order]
    wi, bi = np.nonzero(closure)
    edges = tuple(sorted((int(node_id[w]), int(node_id[b])) for w, b in zip(wi, bi, strict=True)))
    accepts = tuple(frozenset(np.flatnonzero(r).tolist()) for r in acc)
    return PDFA(atoms, alphabet, goals, delta.astype(np.int32), init, accepts, node_of,
                tuple(nodes), edges, semantics)


def node_only_quotient(pdfa: PDFA) -> PDFA:
    """Moore-minimise with output = node (sound for planning; a smaller product).

    Merged states keep the goals accepted in all of them (``accepts`` is then a lower bound;
    the node is exact). The initial state, which stands for the empty word only, is merged into
    a state with the same successors if there is one (its output is a don't-care).
    """
    delta, init, rep, new_of_old = moore_minimize(pdfa.delta, pdfa.node_of, pdfa.initial)
    node_of = pdfa.node_of[rep]
    # The initial state stands only for the empty word (never a trace), so its output is a
    # don't-care: if another state has the same successors it can serve as the initial state.
    if node_of[init] < 0 and delta.shape[1]:
        twins = np.flatnonzero((delta == delta[init]).all(axis=1))
        twins = twins[twins != init]
        if twins.size:
            keep = np.flatnonzero(np.arange(delta.shape[0]) != init)
            remap = np.full(delta.shape[0], -1, dtype=np.int64)
            remap[keep] = np.arange(keep.size)
            remap[init] = remap[twins[0]]
            sub = remap[delta[keep]]
            delta, init, rep2, new_of_sub = moore_minimize(sub, node_of[keep], int(remap[twins[0]]))
            rep = rep[keep[rep2]]
            new_of_old = np.where(new_of_old >= 0, new_of_sub[remap[new_of_old]], -1)
            node_of = pdfa.node_of[rep]
    n = delta.shape[0]
    accepts: list[frozenset[int] | None] = [None] * n
    for old, new in enumerate(new_of_old.tolist()):
        if new >= 0 and not (pdfa.node_of[old] < 0 <= node_of[new]):  # skip don't-cares
            cur = accepts[new]
            accepts[new] = pdfa.accepts[old] if cur is None else cur & pdfa.accepts[old]
    return PDFA(pdfa.atoms, pdfa.alphabet, pdfa.goals, delta, init,
                tuple(a if a is not None else frozenset() for a in accepts),
                node_of.astype(np.int32), pdfa.nodes, pdfa.edges, pdfa.semantics)


def fold_initial(pdfa: PDFA) -> PDFA:
    """Let a twin serve as the initial state when the initial one stands for ε alone.

    No non-empty word re-enters such an initial state, and traces are non-empty, so its
    output never matters; if another state has the same successors, it can be the initial
    state instead. Every other state keeps its exact ``accepts`` set. (This is why the
    garden's PDFA has the paper's 6 states rather than 7.)
    """
    if pdfa.guards is not None:
        return fold_initial_guards(pdfa)
    init = pdfa.initial
    if pdfa.node_of[init] >= 0 or pdfa.n_states < 2:
        return pdfa
    twins = np.flatnonzero((pdfa.delta == pdfa.delta[init]).all(axis=1))
    twins = twins[twins != init]
    if not twins.size or (pdfa.delta == init).any():
        return pdfa
    keep = np.flatnonzero(np.arange(pdfa.n_states) != init)
    order = bfs_order(pdfa.delta, int(twins[0]))
    order = order[np.isin(order, keep)]
    rank = np.full(pdfa.n_states, -1, dtype=np.int64)
    rank[order] = np.arange(order.size)
    delta = rank[pdfa.delta[order]].astype(np.int32)
    return PDFA(pdfa.atoms, pdfa.alphabet, pdfa.goals, delta, 0,
                tuple(pdfa.accepts[q] for q in order), pdfa.node_of[order].astype(np.int32),
                pdfa.nodes, pdfa.edges, pdfa.semantics)


def build_pdfa_guards(
    goal_dfas: Sequence[SymbolicDFA],
    geq: np.ndarray,
    goals: Sequence[GoalInfo],
    atoms: Sequence[str],
    semantics: str = DEFAULT_SEMANTICS,
    max_states: int | None = None,
) -> PDFA:
    """``build_pdfa`` over a symbolic alphabet: the product and its Moore minimisation work
    on guarded edges, never on letters; the result carries ``guards``."""
    from prefc.logic.symbolic import (
        ProductTooLarge,
        canonical_quotient,
        moore_blocks,
        product_reach_symbolic,
    )

    if semantics not in SEMANTICS:
        raise ValueError(f"unknown semantics {semantics!r}; one of {', '.join(SEMANTICS)}")
    k = len(goal_dfas)
    geq = np.asarray(geq, dtype=bool)
    if len(goals) != k or geq.shape != (k, k) or not np.diag(geq).all():
        raise ValueError("one DFA per goal and a reflexive k×k geq are needed")
    max_edges = None if max_states is None else EDGES_PER_STATE * max_states
    try:
        with translation_limits(None, max_edges):
            comps, edges = product_reach_symbolic(goal_dfas, max_states=max_states)
    except ProductTooLarge as exc:
        raise PdfaTooLarge("states", exc.size, max_states or 0) from None
    except TranslationTooLarge as exc:
        raise PdfaTooLarge("edges", exc.size, exc.limit) from None
    acc = np.stack([d.accepting[comps[:, i]] for i, d in enumerate(goal_dfas)], axis=1)
    acc_class = np.unique(acc, axis=0, return_inverse=True)[1].reshape(-1)
    block = moore_blocks(edges, acc_class.tolist())
    new_edges, reps = canonical_quotient(edges, block, 0, goal_dfas[0].space)
    acc = acc[reps]
    n = len(new_edges)
    reached = np.zeros(n, dtype=bool)
    for row in new_edges:
        for target, _ in row:
            reached[target] = True
    pdfa = _with_preference_graph(np.zeros((n, 0), np.int32), 0, acc, geq, tuple(goals),
                                  tuple(atoms), (), semantics, reached=reached)
    return replace(pdfa, guards=tuple(new_edges))


def fold_initial_guards(pdfa: PDFA) -> PDFA:
    """``fold_initial`` for a PDFA with guards (a twin has the same guarded edges)."""
    assert pdfa.guards is not None
    rows = pdfa.guards
    init = pdfa.initial
    if pdfa.node_of[init] >= 0 or pdfa.n_states < 2:
        return pdfa
    if any(t == init for row in rows for t, _ in row):
        return pdfa

    def keys(row: Edges) -> tuple[tuple[int, int], ...]:
        return tuple((t, int(g)) for t, g in row)

    twins = [q for q in range(pdfa.n_states) if q != init and keys(rows[q]) == keys(rows[init])]
    if not twins:
        return pdfa
    order, rank = [twins[0]], {twins[0]: 0}
    head = 0
    while head < len(order):  # BFS in edge order: the canonical numbering
        for t, _ in rows[order[head]]:
            if t not in rank:
                rank[t] = len(order)
                order.append(t)
        head += 1
    guards = tuple(tuple((rank[t], g) for t, g in rows[q]) for q in order)
    return PDFA(pdfa.atoms, (), pdfa.goals, np.zeros((len(order), 0), np.int32), 0,
                tuple(pdfa.accepts[q] for q in order), pdfa.node_of[order].astype(np.int32),
                pdfa.nodes, pdfa.edges, pdfa.semantics, guards)


def guard_edges(pdfa: PDFA) -> list[list]:
    """The guarded transitions ``[from, to, guard]`` (guards as readable formulas over the
    atoms; per state in canonical order). For an explicit alphabet, the letters leading to
    each target as a disjunction of letter cubes."""
    from prefc.logic.guards import SPACE

    out: list[list] = []
    if pdfa.guards is not None:
        for q, row in enumerate(pdfa.guards):
            out.extend([q, t, SPACE.text(g)] for t, g in row)
        return out
    for q in range(pdfa.n_states):
        by_target: dict[int, object] = {}
        for letter, r in enumerate(pdfa.delta[q].tolist()):
            cube = SPACE.letter(pdfa.alphabet[letter], pdfa.atoms)
            by_target[r] = by_target[r] | cube if r in by_target else cube
        out.extend([q, t, SPACE.text(g)] for t, g in by_target.items())
    return out
