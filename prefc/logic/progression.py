"""Native LTLf → DFA translation by formula progression.

The formula is put in negation normal form; a state is a positive Boolean combination
(canonical DNF with absorption) of NNF subformulas that must hold from the next position on.
Reading a letter turns each obligation into a DNF over strong (``X``) and weak (``WX``)
next-obligations; the word read so far is accepted iff some clause has no strong one, and the
successor state strips the next operators. A DFA state is the pair (obligations, accepted-bit);
the result is minimised and numbered canonically.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from prefc.logic.alphabet import Letter
from prefc.logic.budget import current_limits
from prefc.logic.dfa import DFA, minimize
from prefc.logic.ltlf import Formula
from prefc.logic.nnf import (
    AND,
    DNF,
    DNF_FALSE,
    DNF_TRUE,
    FALSE_ID,
    FF,
    LIT,
    NNF,
    NX,
    OR,
    TRUE_ID,
    TT,
    WX,
    Clause,
    U,
    absorb,
    deep_enough,
    dnf_and,
)

# Distinct letters (restricted to the formula's atoms) from which the symbolic translation
# is the faster: benchmarks/bench_ltlf.py --crossover (by letters / symbolic, median over
# random formulas and the pattern families: 32 letters 0.73x, 64 letters 1.8x, 128 2.3x,
# 256 4.9x, and from 128 on never below 1.25x).
SYMBOLIC_FROM_LETTERS = 48


class _Progression(NNF):
    """Memoised progression steps over explicit letters."""

    def __init__(self) -> None:
        super().__init__()
        self.step_memo: dict[tuple[int, int], DNF] = {}
        self.clause_memo: dict[tuple[Clause, int], DNF] = {}
        self.letters: list[frozenset[str]] = []
        self.prop: dict[int, list[bool] | None] = {}  # propositional node -> value per letter
        self.proj: dict[int, list[int]] = {}  # node -> per letter, its restriction to the atoms
        self.atom_col: dict[str, int] = {}
        self.letter_bits = np.zeros((0, 0), dtype=np.int64)

    def _projection(self, node: int) -> list[int]:
        cols = sorted(self.atom_col[a] for a in self.atoms_of(node) if a in self.atom_col)
        if len(cols) > 60:  # too many to pack: letters are their own classes
            proj = list(range(len(self.letters)))
        else:
            weights = np.left_shift(1, np.arange(len(cols), dtype=np.int64))
            proj = (self.letter_bits[:, cols] @ weights).tolist()
        self.proj[node] = proj
        return proj

    def set_letters(self, letters: list[frozenset[str]]) -> None:
        self.letters = letters
        names = sorted(set().union(*letters)) if letters else []
        self.atom_col = {a: i for i, a in enumerate(names)}
        self.letter_bits = np.array([[a in x for a in names] for x in letters],
                                    dtype=np.int64).reshape(len(letters), len(names))
        self.proj.clear()
        self.node_atoms.clear()
        self.prop.clear()
        self.step_memo.clear()
        self.clause_memo.clear()

    def prop_values(self, node: int) -> list[bool] | None:
        """Truth value per letter of a temporal-free node (vectorised), None if temporal."""
        if node in self.prop:
            return self.prop[node]
        vals = self._prop_array(node)
        out = None if vals is None else vals.tolist()
        self.prop[node] = out
        return out

    def _prop_array(self, node: int) -> np.ndarray | None:
        n = self.nodes[node]
        kind = n[0]
        if kind in (TT, FF):
            return np.full(len(self.letters), kind == TT)
        if kind == LIT:
            has = np.fromiter((n[1] in x for x in self.letters), bool, len(self.letters))
            return has if n[2] else ~has
        if kind in (AND, OR):
            a, b = self.prop_values(n[1]), self.prop_values(n[2])
            if a is None or b is None:
                return None
            a_, b_ = np.asarray(a, bool), np.asarray(b, bool)
            return a_ & b_ if kind == AND else a_ | b_
        return None

    # -- progression --
    def step(self, node: int, letter: int) -> DNF:
        proj = self.proj.get(node)
        if proj is None:
            proj = self._projection(node)
        key = (node, proj[letter])  # letters that agree on the node's atoms step alike
        got = self.step_memo.get(key)
        if got is None:
            got = self._step(node, letter)
            self.step_memo[key] = got
        return got

    def _step(self, node: int, letter: int) -> DNF:
        n = self.nodes[node]
        kind = n[0]
        if kind in (AND, OR):
            vals = self.prop_values(node)
            if vals is not None:
                return DNF_TRUE if vals[letter] else DNF_FALSE
        if kind == TT:
            return DNF_TRUE
        if kind == FF:
            return DNF_FALSE
        if kind == LIT:
            return DNF_TRUE if (n[1] in self.letters[letter]) == n[2] else DNF_FALSE
        if kind == AND:
            return dnf_and(self.step(n[1], letter), self.step(n[2], letter))
        if kind == OR:
            return absorb(self.step(n[1], letter) | self.step(n[2], letter))
        if kind == NX:
            return frozenset((frozenset((2 * n[1],)),))
        if kind == WX:
            return frozenset((frozenset((2 * n[1] + 1,)),))
        if kind == U:  # step(ψ) ∨ (step(φ) ∧ Xs(φ U ψ))
            later = dnf_and(self.step(n[1], letter), frozenset((frozenset((2 * node,)),)))
            return absorb(self.step(n[2], letter) | later)
        # _R: step(ψ) ∧ (step(φ) ∨ Xw(φ R ψ))
        wait = absorb(self.step(n[1], letter) | frozenset((frozenset((2 * node + 1,)),)))
        return dnf_and(self.step(n[2], letter), wait)

    def step_clause(self, clause: Clause, letter: int) -> DNF:
        key = (clause, letter)
        got = self.clause_memo.get(key)
        if got is None:
            got = DNF_TRUE
            for node in clause:
                got = dnf_and(got, self.step(node, letter))
                if not got:
                    break
            self.clause_memo[key] = got
        return got

    def successor(self, state: DNF, letter: int) -> tuple[DNF, bool]:
        """(obligations after the letter, whether the word read so far is accepted)."""
        stepped: list[Clause] = []
        for clause in state:
            stepped.extend(self.step_clause(clause, letter))
        accepted = any(all(lit & 1 for lit in c) for c in stepped)
        nxt = []
        for c in stepped:
            targets = {lit >> 1 for lit in c}
            if FALSE_ID in targets:
                continue
            targets.discard(TRUE_ID)
            nxt.append(frozenset(targets))
        return absorb(nxt), accepted


def _project(alphabet: Sequence[Letter], atoms: frozenset[str]) -> tuple[list, np.ndarray]:
    """Distinct restrictions of the letters to ``atoms`` and each letter's restriction index."""
    keys: dict[frozenset[str], int] = {}
    col = np.empty(len(alphabet), dtype=np.int64)
    for i, letter in enumerate(alphabet):
        col[i] = keys.setdefault(frozenset(letter) & atoms, len(keys))
    return list(keys), col


def ltlf_to_dfa(f: Formula, alphabet: Sequence[Letter]) -> DFA:
    """The minimal, complete, canonically numbered DFA of ``f`` on non-empty words.

    Over few distinct letters (restricted to the formula's atoms) progression steps each
    letter (``ltlf_to_dfa_by_letters``); from ``SYMBOLIC_FROM_LETTERS`` on, the symbolic
    translation runs on guards and is read over the letters (the same DFA, numbered alike).
    """
    alphabet = tuple(frozenset(x) for x in alphabet)
    if len(alphabet) < SYMBOLIC_FROM_LETTERS:  # the MDP's few letters: nothing to count
        return ltlf_to_dfa_by_letters(f, alphabet)
    with deep_enough(f):
        atoms = f.atoms
    if len({x & atoms for x in alphabet}) < SYMBOLIC_FROM_LETTERS:
        return ltlf_to_dfa_by_letters(f, alphabet)
    from prefc.logic.symbolic import to_explicit  # dd only where guards pay off
    from prefc.logic.symbolic_progression import ltlf_to_symbolic

    return to_explicit(ltlf_to_symbolic(f), alphabet)


def ltlf_to_dfa_by_letters(f: Formula, alphabet: Sequence[Letter]) -> DFA:
    """``ltlf_to_dfa`` by progression over the explicit letters."""
    alphabet = tuple(frozenset(x) for x in alphabet)
    prog = _Progression()
    with deep_enough(f):
        root = prog.nnf(f)
        keys, col = _project(alphabet, f.atoms)
        prog.set_letters(keys)
        if root == TRUE_ID:
            start: tuple[DNF, bool] = (DNF_TRUE, False)
        elif root == FALSE_ID:
            start = (DNF_FALSE, False)
        else:
            start = (frozenset((frozenset((root,)),)), False)
        index = {start: 0}
        states = [start]
        rows: list[list[int]] = []
        limits = current_limits()
        head = 0
        while head < len(states):
            limits.check(len(states))
            obligations, _ = states[head]
            head += 1
            row = []
            for letter in range(len(keys)):
                nxt = prog.successor(obligations, letter)
                got = index.get(nxt)
                if got is None:
                    got = len(states)
                    index[nxt] = got
                    states.append(nxt)
                row.append(got)
            rows.append(row)
    small = np.asarray(rows, dtype=np.int64).reshape(len(states), len(keys))
    delta = small[:, col] if len(alphabet) else np.zeros((len(states), 0), np.int64)
    accepting = np.array([acc for _, acc in states], dtype=bool)
    return minimize(DFA(alphabet, delta.astype(np.int32), accepting, 0))
