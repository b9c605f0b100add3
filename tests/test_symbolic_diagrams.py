"""Products on shared diagrams (``prefc.logic.diagrams``, ``prefc.logic.diagram_product``)
against the BDD-guarded products and the explicit translation: the same minimal canonical
DFAs, whatever order the diagrams test the atoms in."""

from __future__ import annotations

import random
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings

from prefc.logic import cubes, diagrams
from prefc.logic import symbolic as sym
from prefc.logic.alphabet import powerset_alphabet
from prefc.logic.budget import TranslationTooLarge, translation_limits
from prefc.logic.families import gfand, read_formula
from prefc.logic.guards import GuardSpace
from prefc.logic.progression import ltlf_to_dfa_by_letters
from prefc.logic.symbolic_progression import ltlf_to_symbolic
from tests.test_automata import evaluate
from tests.test_symbolic import ATOMS, formula_and_atoms

RANDOM = Path(__file__).parent / "data" / "ltlf" / "random"
REVERSED = GuardSpace()  # diagrams test the atoms of the formulas in reverse order here
for _atom in reversed(ATOMS):
    REVERSED.var(_atom)


@contextmanager
def on_diagrams(enabled: bool = True):
    """Every product of two DFAs on diagrams, however small (or none at all)."""
    old = sym.FLAT_FROM, sym.DIAGRAMS_DEGREE
    sym.FLAT_FROM, sym.DIAGRAMS_DEGREE = (0, 0.0) if enabled else (old[0], float("inf"))
    try:
        yield
    finally:
        sym.FLAT_FROM, sym.DIAGRAMS_DEGREE = old


@settings(max_examples=150, deadline=None)
@given(formula_and_atoms(), formula_and_atoms())
def test_boolean_operations_on_diagrams_are_the_bdd_ones(c1, c2) -> None:
    (f, a1), (g, a2) = c1, c2
    sf, sg = ltlf_to_symbolic(f, a1), ltlf_to_symbolic(g, a2)
    for op in (sym.intersection, sym.union, sym.iff):
        want = op(sf, sg)
        with on_diagrams():
            got = op(sf, sg)
            again = op(got, sf)  # a product of a product on diagrams
            negated = sym.complement(got)
        assert isinstance(got.edges, diagrams.DiagramEdges)
        assert got.n_edges == want.n_edges  # counted on the diagram, before any guard exists
        assert got.same_as(want), (str(f), str(g), op.__name__)
        assert got.alphabet == want.alphabet  # read off the diagram, before the guards
        assert [_keys(row) for row in got.edges] == [_keys(row) for row in want.edges]
        assert again.same_as(op(want, sf))
        assert negated.same_as(sym.complement(want))


@settings(max_examples=150, deadline=None)
@given(case=formula_and_atoms())
def test_translation_on_diagrams_is_the_explicit_one(case) -> None:
    f, atoms = case
    with on_diagrams():
        got = ltlf_to_symbolic(f, atoms)
        reordered = ltlf_to_symbolic(f, atoms, space=REVERSED)
    alphabet = powerset_alphabet(atoms)
    want = ltlf_to_dfa_by_letters(f, alphabet)
    assert sym.to_explicit(got, alphabet).same_as(want), str(f)
    assert got.same_as(ltlf_to_symbolic(f, atoms))
    assert sym.to_explicit(reordered, alphabet).same_as(want)


@settings(max_examples=100, deadline=None)
@given(case=formula_and_atoms())
def test_diagrams_of_guards_and_of_cube_rows_give_back_the_guards(case) -> None:
    f, atoms = case
    d = ltlf_to_symbolic(f, atoms)
    c = cubes.from_guards(d.edges, d.atoms, d.space)
    keys = [tuple((t, int(g)) for t, g in row) for row in d.edges]
    from_rows = diagrams.from_cubes(c.n, c.atoms, c.src, c.tgt, c.pos, c.neg, d.space)
    got = diagrams.from_guards(d.edges, d.atoms, d.space)
    for back in (from_rows, got):
        assert [tuple((t, int(g)) for t, g in r) for r in diagrams.guards(back, d.space)] == keys
    assert all((np.array_equal(x, y) for x, y in zip(
        (got.level, got.lo, got.hi, got.roots),
        (from_rows.level, from_rows.lo, from_rows.hi, from_rows.roots), strict=True)))
    assert diagrams.count_edges(got) == d.n_edges
    assert (np.diff(got.level) <= 0).all()  # deepest level first
    inner = got.lo >= 0
    assert (got.level[got.lo[inner]] > got.level[inner]).all()


def _keys(row) -> tuple[tuple[int, int], ...]:
    return tuple((t, int(g)) for t, g in row)


def _on_diagram_edges(d: sym.SymbolicDFA) -> sym.SymbolicDFA:
    moves = diagrams.from_guards(d.edges, d.atoms, d.space)
    return sym.SymbolicDFA(d.atoms, diagrams.DiagramEdges(moves, d.space), d.accepting,
                           d.initial, d.space)


def test_same_as_compares_the_moves_of_diagrams() -> None:
    ga, gb = (ltlf_to_symbolic(read_formula(t), ["a", "b"]) for t in ("G a", "G b"))
    assert np.array_equal(ga.accepting, gb.accepting)
    da = _on_diagram_edges(ga)
    assert da.same_as(ga) and ga.same_as(da) and da.same_as(_on_diagram_edges(ga))
    assert not da.same_as(gb) and not gb.same_as(da)
    assert not da.same_as(_on_diagram_edges(gb))


def test_gfand_on_diagrams() -> None:
    with on_diagrams(False):
        want = ltlf_to_symbolic(gfand(9))
    with on_diagrams():
        got = ltlf_to_symbolic(gfand(9))
    assert got.n_states == 2 ** 8 + 1
    assert got.same_as(want)
    assert got.edges.sinks(got.accepting, False) == sym.sinks(want, False)


def test_the_limits_stop_a_product_on_diagrams() -> None:
    f = read_formula("!(G(a -> F b) & G(c -> F d)) & !(G(e -> F f) & G(g -> F h))")
    with on_diagrams():
        d = ltlf_to_symbolic(f)
        n, e = d.n_states, d.n_edges
        with translation_limits(n, e):
            assert ltlf_to_symbolic(f).n_states == n
        with translation_limits(n - 1, None), pytest.raises(TranslationTooLarge) as err:
            ltlf_to_symbolic(f)
        assert err.value.what == "states"
        with translation_limits(None, e - 1), pytest.raises(TranslationTooLarge) as err:
            ltlf_to_symbolic(f)
        assert err.value.what == "edges"


def test_the_random_conjunction_mona_crashes_on() -> None:
    """case_08_50_05: eight parts ¬(G(a → F b) ∧ G(c → F d)) over 28 atoms. MONA builds
    49,153 states (with its state for the dummy first position) and dies printing them;
    here it is 49,152 states of about 1.85·10⁹ guarded edges, checked on random words
    against the LTLf semantics."""
    f = read_formula((RANDOM / "case_08_50_05.ltlf").read_text())
    d = ltlf_to_symbolic(f)
    assert isinstance(d.edges, diagrams.DiagramEdges)
    assert d.n_states == 49_152
    assert diagrams.count_edges(d.edges.diagrams, 10_000_000) > 10_000_000
    q = d.edges.diagrams
    rng = random.Random(8)
    atoms, bits = list(q.atoms), q.bits
    for _ in range(300):
        word = [frozenset(a for a in atoms if rng.random() < 0.15)
                for _ in range(rng.randint(1, 12))]
        state = d.initial
        for letter in word:  # one path down the state's diagram per letter
            ref = q.roots[state]
            while ref >= 0:
                ref = q.hi[ref] if atoms[q.level[ref]] in letter else q.lo[ref]
            state = ~ref
        assert bool(d.accepting[state]) == evaluate(f, word), word
    assert len(bits) == len(atoms) == 28
