"""LTLf → symbolic DFA: formula progression on BDDs, composed over the Boolean skeleton.

The progression is the one of ``prefc.logic.progression`` with the letter left symbolic. A
state is a propositional formula over obligation variables ``ψ holds from here`` — a BDD, so
states equal up to propositional reasoning are one state. Stepping a state substitutes each
obligation by its one-step unfolding, a BDD over the atoms and the next-obligations ``X ψ`` /
``WX ψ``; the atoms sit on top of the variable order, so the distinct sub-BDDs below them are
the successors and the paths to them their guards. The cost follows the automaton and the
formula, never the 2ⁿ letters. State identity also uses sound temporal implications between
obligations (``ψ ⇒ φ U ψ``, ``φ R ψ ⇒ ψ``, monotonicity, …): two states equal under them are
one, which keeps e.g. ``p1 U (p2 U … pn)`` linear before minimisation.

A formula whose Boolean skeleton has several temporal leaves is translated compositionally:
each leaf on its own, then products with minimisation on the way (smallest first), complement
for negation — the technique of the fastest LTLf tools.
"""

from __future__ import annotations

import heapq
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from prefc.logic import symbolic as sym
from prefc.logic.budget import current_limits
from prefc.logic.guards import SPACE, Guard, GuardSpace, paused_gc
from prefc.logic.ltlf import Formula
from prefc.logic.nnf import (
    AND,
    FALSE_ID,
    FF,
    LIT,
    NNF,
    NX,
    OR,
    TRUE_ID,
    TT,
    WX,
    U,
    deep_enough,
)
from prefc.logic.nnf import R as REL

_BOOLEAN = ("and", "or", "implies", "iff", "not")
_TEMPORAL = ("X", "WX", "F", "G", "U", "R", "last")
_MAX_IMPLICATION_PAIRS = 250_000  # obligations² beyond which no implications are collected


class _SymbolicProgression(NNF):
    """One formula's NNF, its obligation variables and memoised one-step unfoldings."""

    def __init__(self, f: Formula, space: GuardSpace, m: Any, tag: int) -> None:
        """``m``: a manager whose first variables are (at least) the atoms of ``f``, shared
        by the leaves of one translation; ``tag`` keeps this leaf's variables its own."""
        super().__init__()
        self.space = space
        self.m = m
        self.tag = tag
        self.atom_set = set(f.atoms)
        self.root = self.nnf(f)
        self.unfold_memo: dict[int, object] = {}
        self.end_memo: dict[int, object] = {}
        self.step_memo: dict[int, tuple] = {}  # state node -> (node, stepped)
        self.end_state_memo: dict[int, tuple] = {}  # state node -> (node, at the end)
        self.one = int(m.true) if not m.true.negated else int(~m.true)
        self.obligation: dict[str, int] = {}  # variable name -> node
        self.var_of: dict[int, object] = {}  # node -> its variable
        self.implies_memo: dict[tuple[int, int], bool] = {}
        self.close: dict[str, object] = {}  # variable -> its closure (see collect_closure)

    # -- variables: $<id> = "node holds from here" (the next position, when stepping) --
    def var(self, node: int):
        got = self.var_of.get(node)
        if got is None:
            name = f"${self.tag}.{node}"
            self.m.declare(name)
            self.obligation[name] = node
            got = self.var_of[node] = self.m.var(name)
        return got

    def unfold(self, node: int):
        """The BDD of ``node`` at a position that has a next one, over the atoms and the
        closure of its next-obligations (X ψ and WX ψ alike: ψ holds from the next
        position; see ``collect_closure``)."""
        got = self.unfold_memo.get(node)
        if got is None:
            got = self._unfold(node)
            self.unfold_memo[node] = got
        return got

    def _unfold(self, node: int):
        n = self.nodes[node]
        kind = n[0]
        if kind == TT:
            return self.m.true
        if kind == FF:
            return self.m.false
        if kind == LIT:
            v = self.m.var(n[1])
            return v if n[2] else ~v
        if kind == AND:
            return self.unfold(n[1]) & self.unfold(n[2])
        if kind == OR:
            return self.unfold(n[1]) | self.unfold(n[2])
        if kind in (NX, WX):
            return self.next(n[1])
        if kind == U:  # ψ ∨ (φ ∧ X(φ U ψ))
            return self.unfold(n[2]) | (self.unfold(n[1]) & self.next(node))
        # R: ψ ∧ (φ ∨ WX(φ R ψ))
        return self.unfold(n[2]) & (self.unfold(n[1]) | self.next(node))

    def next(self, node: int):
        if node == TRUE_ID:
            return self.m.true
        if node == FALSE_ID:
            return self.m.false
        v = self.var(node)
        return self.close.get(f"${self.tag}.{node}", v)

    def at_end(self, node: int):
        """The BDD (over the atoms) of ``node`` at the last position: X fails, WX holds."""
        got = self.end_memo.get(node)
        if got is None:
            n = self.nodes[node]
            kind = n[0]
            if kind in (TT, FF, LIT, AND, OR):
                got = self.unfold(node) if kind in (TT, FF, LIT) else (
                    self.at_end(n[1]) & self.at_end(n[2]) if kind == AND
                    else self.at_end(n[1]) | self.at_end(n[2]))
            elif kind == NX:
                got = self.m.false
            elif kind == WX:
                got = self.m.true
            else:  # U: ψ ∨ (φ ∧ false); R: ψ ∧ (φ ∨ true)
                got = self.at_end(n[2])
            self.end_memo[node] = got
        return got

    # -- sound syntactic implication between NNF nodes (on non-empty traces) --
    def implies(self, x: int, y: int) -> bool:
        if x in (y, FALSE_ID) or y == TRUE_ID:
            return True
        key = (x, y)
        got = self.implies_memo.get(key)
        if got is None:
            got = self._implies(x, y)
            self.implies_memo[key] = got
        return got

    def _implies(self, x: int, y: int) -> bool:
        nx, ny = self.nodes[x], self.nodes[y]
        kx, ky = nx[0], ny[0]
        if ky == AND:
            return self.implies(x, ny[1]) and self.implies(x, ny[2])
        if kx == OR:
            return self.implies(nx[1], y) and self.implies(nx[2], y)
        if kx == AND and (self.implies(nx[1], y) or self.implies(nx[2], y)):
            return True
        if ky == OR and (self.implies(x, ny[1]) or self.implies(x, ny[2])):
            return True
        if ky == U:  # ψ ⇒ φ U ψ, and U is monotone
            if self.implies(x, ny[2]):
                return True
            if kx == U and self.implies(nx[1], ny[1]) and self.implies(nx[2], ny[2]):
                return True
        if ky == REL:  # φ ∧ ψ ⇒ φ R ψ, and R is monotone
            if self.implies(x, ny[1]) and self.implies(x, ny[2]):
                return True
            if kx == REL and self.implies(nx[1], ny[1]) and self.implies(nx[2], ny[2]):
                return True
        if kx == REL and self.implies(nx[2], y):  # φ R ψ ⇒ ψ
            return True
        if kx in (NX, WX) and ky in (NX, WX) and (kx == NX or ky == WX):
            return self.implies(nx[1], ny[1])
        return False

    def collect_closure(self) -> None:
        """Closure map under the implications between obligations (transitively closed).

        If x ⇒ y on every suffix, then "x holds from the next position" implies the same
        of y. Evaluating a BDD on the closure of an assignment (``$y := $y ∨ ⋁ $x``)
        changes it only on assignments no trace produces, and it is canonical there: two
        steps that agree on every consistent assignment become the same BDD, hence the
        same state. Next-obligations are built closed (``next``), so every successor is.
        """
        nodes = sorted({n for n in self.obligation.values() if n not in (TRUE_ID, FALSE_ID)})
        m = len(nodes)
        if m < 2 or m * m > _MAX_IMPLICATION_PAIRS:
            return
        imp = np.array([[x != y and self.implies(x, y) for y in nodes] for x in nodes],
                       dtype=bool)
        if not imp.any():
            return
        reach = imp.astype(np.float32)
        while True:  # transitive closure by squaring
            nxt = ((reach + reach @ reach) > 0).astype(np.float32)
            if np.array_equal(nxt, reach):
                break
            reach = nxt
        closed = reach > 0
        np.fill_diagonal(closed, False)
        for j, y in enumerate(nodes):
            below = [nodes[i] for i in np.flatnonzero(closed[:, j])]
            if below:
                g = self.var(y)
                for x in below:
                    g = g | self.var(x)
                self.close[f"${self.tag}.{y}"] = g

    # -- one step of a state --
    def successors(self, state) -> dict[tuple[int, bool], tuple[object, Guard]]:
        """Per successor (key, accepted): (its state BDD, the guard of the letters)."""
        stepped = self._substitute(state, self.unfold, self.step_memo)
        accept = self._substitute(state, self.at_end, self.end_state_memo)  # atoms only
        guard_of = self._atom_paths(stepped)
        acc_guard = self._to_space(accept)
        out: dict[tuple[int, bool], tuple[object, Guard]] = {}
        false = self.space.false
        for b, g in guard_of:
            for acc, part in ((True, g & acc_guard), (False, g & ~acc_guard)):
                if part != false:
                    out[(int(b), acc)] = (b, part)
        return out

    def _substitute(self, u, value: Callable, memo: dict):
        """``u`` (over obligation variables) with each variable replaced by ``value`` of
        its node, node by node with ``ite``; ``memo`` is kept across the states of the
        translation, which share most of their nodes (CUDD's vector composition starts
        afresh on every call)."""
        neg = u.negated
        r = ~u if neg else u
        k = int(r)
        got = memo.get(k)
        if got is None:
            if k == self.one:
                got = (r, r)
            else:
                lo = self._substitute(r.low, value, memo)
                hi = self._substitute(r.high, value, memo)
                got = (r, self.m.ite(value(self.obligation[r.var]), hi, lo))
            memo[k] = got
        return ~got[1] if neg else got[1]

    def _atom_paths(self, top) -> list[tuple[object, Guard]]:
        """The nodes below the atoms reached from ``top`` (the atoms on top of the order),
        each with the guard (in the guard space) of the letters that lead to it."""
        guard: dict[int, Guard] = {int(top): self.space.true}
        seen = {int(top)}
        stack = [top]
        internal: list = []
        boundary: list = []
        while stack:
            u = stack.pop()
            if u.var in self.atom_set:
                internal.append(u)
                low, high = u.low, u.high
                if u.negated:
                    low, high = ~low, ~high
                for c in (low, high):
                    k = int(c)
                    if k not in seen:
                        seen.add(k)
                        stack.append(c)
            else:
                boundary.append(u)
        internal.sort(key=lambda u: u.level)
        for u in internal:
            g = guard.pop(int(u))
            v = self.space.var(u.var)
            low, high = u.low, u.high
            if u.negated:
                low, high = ~low, ~high
            for c, part in ((low, g & ~v), (high, g & v)):
                k = int(c)
                guard[k] = guard[k] | part if k in guard else part
        return [(b, guard[int(b)]) for b in boundary]

    def _to_space(self, u) -> Guard:
        """An atoms-only BDD of this manager as a guard of the guard space."""
        paths = self._atom_paths(u)
        out = self.space.false
        for b, g in paths:
            if b == self.m.true:
                out = out | g
        return out


class _Scratch:
    """The progression manager of one translation (the space's reused work manager): the
    formula's atoms above every obligation variable of this translation, each leaf's
    variables under a tag of its own."""

    def __init__(self, f: Formula, space: GuardSpace) -> None:
        self.space = space
        self.m = space.scratch()
        if f.atoms:
            self.m.declare(*sorted(f.atoms))

    def progression(self, f: Formula) -> _SymbolicProgression:
        self.space.scratch_tags += 1
        return _SymbolicProgression(f, self.space, self.m, self.space.scratch_tags)


def _progression_dfa(f: Formula, scratch: _Scratch, canonical: bool) -> sym.SymbolicDFA:
    space = scratch.space
    prog = scratch.progression(f)
    root = prog.root
    for node in range(len(prog.nodes)):  # every obligation variable, before the closure
        kind = prog.nodes[node][0]
        if kind in (U, REL):
            prog.var(node)
        elif kind in (NX, WX) and prog.nodes[node][1] not in (TRUE_ID, FALSE_ID):
            prog.var(prog.nodes[node][1])
    if root not in (TRUE_ID, FALSE_ID):
        prog.var(root)
    prog.collect_closure()
    start_state = prog.next(root)
    states = [start_state]
    index = {(int(start_state), False): 0}
    accepting = [False]
    edges: list[sym.Edges] = []
    limits = current_limits()
    n_edges = 0
    head = 0
    while head < len(states):
        limits.check(len(states), n_edges)
        state = states[head]
        head += 1
        row = []
        for key, (nxt, g) in prog.successors(state).items():
            got = index.get(key)
            if got is None:
                got = len(states)
                index[key] = got
                states.append(nxt)
                accepting.append(key[1])
            row.append((got, g))
        edges.append(tuple(row))
        n_edges += len(row)
    limits.check(len(states), n_edges)
    states.clear()
    prog.unfold_memo.clear()
    prog.end_memo.clear()
    prog.step_memo.clear()
    prog.end_state_memo.clear()
    prog.close.clear()
    return sym.minimize_symbolic(sorted(f.atoms), edges, accepting, 0, space,
                                 canonical=canonical)


def _temporal_leaves(f: Formula) -> int:
    """How many maximal temporal subformulas the Boolean skeleton of ``f`` has."""
    if f.op in _TEMPORAL:
        return 1
    if f.op in _BOOLEAN:
        return sum(_temporal_leaves(a) for a in f.args)
    return 0


def _flatten(f: Formula, op: str) -> list[Formula]:
    out, stack = [], [f]
    while stack:
        g = stack.pop()
        if g.op == op:
            stack.extend(reversed(g.args))
        else:
            out.append(g)
    return out


def _fold(parts: list[sym.SymbolicDFA], op: Callable, canonical: bool) -> sym.SymbolicDFA:
    """Combine pairwise, always the two smallest first (minimising each product); only the
    last product is numbered canonically, if asked."""
    heap = [(d.n_states, i, d) for i, d in enumerate(parts)]
    heapq.heapify(heap)
    count = len(heap)
    while len(heap) > 1:
        _, _, a = heapq.heappop(heap)
        _, _, b = heapq.heappop(heap)
        c = op(a, b, canonical=canonical and not heap)
        heapq.heappush(heap, (c.n_states, count, c))
        count += 1
    return heap[0][2]


def _build(f: Formula, scratch: _Scratch, canonical: bool = False) -> sym.SymbolicDFA:
    """The minimal DFA of ``f``; numbered canonically if ``canonical``, else in any order
    (the automata inside a translation: only its result is numbered canonically)."""
    if f.op not in _BOOLEAN or _temporal_leaves(f) < 2:
        return _progression_dfa(f, scratch, canonical)
    if f.op in ("and", "or"):
        parts = [_build(g, scratch) for g in _flatten(f, f.op)]
        return _fold(parts, sym.intersection if f.op == "and" else sym.union, canonical)
    if f.op == "not":
        return sym.complement(_build(f.args[0], scratch), canonical=canonical)
    a, b = (_build(g, scratch) for g in f.args)
    if f.op == "implies":
        return sym.union(sym.complement(a, canonical=False), b, canonical=canonical)
    return sym.iff(a, b, canonical=canonical)


def _appearance(f: Formula) -> list[str]:
    """The atoms of ``f`` in the order they first appear, left to right."""
    seen: dict[str, None] = {}
    stack = [f]
    while stack:
        g = stack.pop()
        if g.op == "atom":
            seen.setdefault(g.name)
        stack.extend(reversed(g.args))
    return list(seen)


def ltlf_to_symbolic(f: Formula, atoms: Sequence[str] | None = None,
                     space: GuardSpace = SPACE) -> sym.SymbolicDFA:
    """The minimal, complete, canonically numbered symbolic DFA of ``f`` on non-empty words,
    over the powerset of ``atoms`` (default: the formula's own atoms)."""
    if not all(a in space.bdd.vars for a in f.atoms):
        for a in _appearance(f):  # the variable order of new atoms (prefc.logic.diagrams)
            space.var(a)
    with deep_enough(f), paused_gc():
        d = _build(f, _Scratch(f, space), canonical=True)
    limits = current_limits()  # the result itself: its fresh initial state adds edges
    limits.check(d.n_states, 0 if limits.max_edges is None else d.n_edges)
    names = tuple(sorted(set(atoms if atoms is not None else ()) | set(f.atoms)))
    return sym.SymbolicDFA(names, d.edges, np.asarray(d.accepting, dtype=bool), d.initial,
                           space)
