"""Review of the products on shared diagrams: the diagram route against the BDD route and
the explicit translation, on random formulas and on edge cases (one-state DFAs, sinks on
both sides, operands on rows / tuples / diagrams, extra atoms, another variable order,
the translation limits at their boundary, the letter view)."""

from __future__ import annotations

import random

import numpy as np
import pytest
from hypothesis import given, settings

from prefc.logic import cubes, diagrams
from prefc.logic import dfa as explicit
from prefc.logic import symbolic as sym
from prefc.logic.alphabet import powerset_alphabet
from prefc.logic.budget import TranslationTooLarge, translation_limits
from prefc.logic.families import read_formula
from prefc.logic.guards import GuardSpace
from prefc.logic.progression import ltlf_to_dfa_by_letters
from prefc.logic.symbolic_progression import ltlf_to_symbolic
from tests.test_automata import random_formula
from tests.test_symbolic import ATOMS, formula_and_atoms
from tests.test_symbolic_diagrams import on_diagrams

OPS = ((sym.intersection, explicit.intersection), (sym.union, explicit.union),
       (sym.iff, None))


OTHER = GuardSpace()  # another variable order: the extra atom first, then ATOMS reversed
for _atom in ["zz_extra", *reversed(ATOMS)]:
    OTHER.var(_atom)


def as_diagrams(d: sym.SymbolicDFA) -> sym.SymbolicDFA:
    moves = diagrams.from_guards(list(d.edges), d.atoms, d.space)
    return sym.SymbolicDFA(d.atoms, diagrams.DiagramEdges(moves, d.space), d.accepting,
                           d.initial, d.space)


def as_rows(d: sym.SymbolicDFA) -> sym.SymbolicDFA:
    rows = cubes.from_guards(list(d.edges), d.atoms, d.space)
    assert rows is not None
    return sym.SymbolicDFA(d.atoms, cubes.LazyEdges(rows, d.space), d.accepting,
                           d.initial, d.space)


def keys(d: sym.SymbolicDFA) -> list[tuple[tuple[int, int], ...]]:
    return [tuple((t, int(g)) for t, g in row) for row in d.edges]


def explicit_iff(a, b):
    return explicit.complement(explicit.union(
        explicit.intersection(a, explicit.complement(b)),
        explicit.intersection(explicit.complement(a), b)))


def check_alike(got: sym.SymbolicDFA, want: sym.SymbolicDFA, alphabet) -> None:
    """Everything observable of two DFAs of one language, one on diagrams."""
    assert got.same_as(want) and want.same_as(got)
    assert got.n_states == want.n_states and got.initial == want.initial
    assert np.array_equal(got.accepting, want.accepting)
    assert got.n_edges == want.n_edges
    for v in (False, True):
        assert sym.sinks(got, v) == sym.sinks(want, v)
    assert np.array_equal(sym.explicit_table(got, alphabet), sym.explicit_table(want, alphabet))
    assert keys(got) == keys(want)  # materialised in the same order
    assert got.n_edges == want.n_edges  # and still after materialisation
    assert sym.to_explicit(got, alphabet).same_as(sym.to_explicit(want, alphabet))


# --------------------------------------------------------------------------------------------
# Random formulas
# --------------------------------------------------------------------------------------------


@settings(max_examples=60, deadline=None)
@given(formula_and_atoms(), formula_and_atoms())
def test_products_on_every_form_of_operand_are_the_bdd_ones(c1, c2) -> None:
    (f, a1), (g, a2) = c1, c2
    with on_diagrams(False):
        sf, sg = ltlf_to_symbolic(f, a1), ltlf_to_symbolic(g, a2)
    atoms = sorted(set(a1) | set(a2))
    alphabet = powerset_alphabet(atoms)
    ef, eg = (ltlf_to_dfa_by_letters(h, alphabet) for h in (f, g))
    forms_f = (sf, as_diagrams(sf), as_rows(sf))
    forms_g = (sg, as_diagrams(sg), as_rows(sg))
    for op, e_op in OPS:
        with on_diagrams(False):
            want = op(sf, sg)
        oracle = e_op(ef, eg) if e_op else explicit_iff(ef, eg)
        assert sym.to_explicit(want, alphabet).same_as(oracle)
        for x in forms_f:
            for y in forms_g:
                if x is sf and y is sg:
                    continue
                with on_diagrams(True):
                    got = op(x, y)
                assert isinstance(got.edges, diagrams.DiagramEdges)
                check_alike(got, want, alphabet)


@settings(max_examples=80, deadline=None)
@given(formula_and_atoms())
def test_complement_of_a_diagram_dfa(case) -> None:
    f, atoms = case
    alphabet = powerset_alphabet(atoms)
    d = ltlf_to_symbolic(f, atoms)
    want = sym.complement(d)
    got = sym.complement(as_diagrams(d))
    assert isinstance(got.edges, diagrams.DiagramEdges)
    check_alike(got, want, alphabet)
    assert sym.to_explicit(got, alphabet).same_as(
        explicit.complement(ltlf_to_dfa_by_letters(f, alphabet)))
    back = sym.complement(got)  # Σ⁺ \ (Σ⁺ \ L) = L
    assert back.same_as(d) and d.same_as(back)


@settings(max_examples=80, deadline=None)
@given(formula_and_atoms())
def test_translation_on_diagrams_with_extra_atoms_and_another_order(case) -> None:
    f, atoms = case
    extra = [*atoms, "zz_extra"]
    alphabet = powerset_alphabet(extra)
    want = ltlf_to_dfa_by_letters(f, alphabet)
    with on_diagrams(False):
        base = ltlf_to_symbolic(f, extra)
    with on_diagrams(True):
        got = ltlf_to_symbolic(f, extra)
    assert got.atoms == base.atoms == tuple(sorted(extra))
    assert sym.to_explicit(got, alphabet).same_as(want), str(f)
    assert got.same_as(base) and base.same_as(got)
    assert np.array_equal(sym.explicit_table(got, alphabet), sym.explicit_table(base, alphabet))
    other = OTHER
    with on_diagrams(False):
        base2 = ltlf_to_symbolic(f, extra, space=other)
    with on_diagrams(True):
        got2 = ltlf_to_symbolic(f, extra, space=other)
    assert sym.to_explicit(got2, alphabet).same_as(want), str(f)
    assert got2.same_as(base2) and base2.same_as(got2)
    assert keys(got2) == keys(base2)


# --------------------------------------------------------------------------------------------
# Targeted cases
# --------------------------------------------------------------------------------------------

SMALL = ["true", "false", "last", "a", "!a", "X a", "G a", "F a", "G false", "F b",
         "a U b", "G (a -> F b)", "WX false"]


@pytest.mark.parametrize("left", SMALL)
@pytest.mark.parametrize("right", SMALL)
def test_small_and_one_state_operands(left: str, right: str) -> None:
    """One-state DFAs (true, false, last's sinks), sinks on both sides deciding for and
    against, iff (no deciding sink), operands in every form."""
    f, g = read_formula(left), read_formula(right)
    atoms = ["a", "b"]
    alphabet = powerset_alphabet(atoms)
    ef, eg = (ltlf_to_dfa_by_letters(h, alphabet) for h in (f, g))
    sf, sg = ltlf_to_symbolic(f, atoms), ltlf_to_symbolic(g, atoms)
    own_f, own_g = ltlf_to_symbolic(f), ltlf_to_symbolic(g)  # atoms in one operand only
    for op, e_op in OPS:
        oracle = e_op(ef, eg) if e_op else explicit_iff(ef, eg)
        with on_diagrams(False):
            want = op(sf, sg)
        assert sym.to_explicit(want, alphabet).same_as(oracle)
        for x, y in ((as_diagrams(sf), sg), (sf, as_diagrams(sg)),
                     (as_diagrams(sf), as_diagrams(sg))):
            with on_diagrams(True):
                got = op(x, y)
            check_alike(got, want, alphabet)
        with on_diagrams(False):
            want_own = op(own_f, own_g)
        with on_diagrams(True):
            got_own = op(as_diagrams(own_f), own_g)
            got_own2 = op(own_f, own_g)
        assert got_own.atoms == want_own.atoms
        check_alike(got_own, want_own, alphabet)
        check_alike(got_own2, want_own, alphabet)


@pytest.mark.parametrize("text", ["true", "false", "last", "!last", "G false"])
def test_one_state_dfas_on_diagrams(text: str) -> None:
    d = ltlf_to_symbolic(read_formula(text), ["a"])
    q = as_diagrams(d)
    assert q.same_as(d) and d.same_as(q)
    assert q.n_edges == d.n_edges
    assert sym.sinks(q, True) == sym.sinks(d, True)
    assert sym.sinks(q, False) == sym.sinks(d, False)
    c = sym.complement(q)
    assert c.same_as(sym.complement(d))
    alphabet = powerset_alphabet(["a"])
    assert np.array_equal(sym.explicit_table(c, alphabet),
                          sym.explicit_table(sym.complement(d), alphabet))


def test_same_as_between_a_diagram_and_a_tuple_dfa_both_ways() -> None:
    atoms = ["a", "b"]
    texts = ["G a", "G b", "F a", "a U b", "b U a", "X a", "G (a -> F b)", "true", "last"]
    ds = [ltlf_to_symbolic(read_formula(t), atoms) for t in texts]
    for i, x in enumerate(ds):
        for j, y in enumerate(ds):
            same = i == j
            for u, v in ((as_diagrams(x), y), (x, as_diagrams(y)),
                         (as_diagrams(x), as_diagrams(y)), (as_rows(x), as_diagrams(y))):
                assert u.same_as(v) == same, (texts[i], texts[j])
                assert v.same_as(u) == same, (texts[i], texts[j])


def test_same_as_tells_apart_moves_that_differ_in_one_state_only() -> None:
    """Same acceptance and size, moves differ on one letter of one state."""
    a = ltlf_to_symbolic(read_formula("a U b"), ["a", "b"])
    b = ltlf_to_symbolic(read_formula("b R a"), ["a", "b"])  # other moves if not same
    if a.n_states == b.n_states and np.array_equal(a.accepting, b.accepting):
        assert as_diagrams(a).same_as(b) == a.same_as(b)
        assert b.same_as(as_diagrams(a)) == b.same_as(a)


LIMIT_CASES = ["G(a -> F b) & G(c -> F d)", "!(G(a -> F b) & G(c -> F d))",
               "(F a & F b & F c) | G d", "(a U b) <-> (c U d)", "F a & F b & F c & F d"]


def _least_passing(f, states: bool) -> int:
    k = 0
    while not _passes(f, k, None) if states else not _passes(f, None, k):
        k += 1
    return k


@pytest.mark.parametrize("text", LIMIT_CASES)
def test_limits_at_the_boundary_on_diagrams(text: str) -> None:
    """The least limits under which the translation on diagrams passes are at least the
    result's counts (a passing translation never exceeds its limits), the translation
    under them is the unlimited one, and one less raises with the right reason."""
    f = read_formula(text)
    with on_diagrams(True):
        d = ltlf_to_symbolic(f)
        n, e = d.n_states, d.n_edges
        ns, es = _least_passing(f, True), _least_passing(f, False)
        assert ns >= n and es >= e
        with translation_limits(ns, es):
            assert ltlf_to_symbolic(f).same_as(d)
        with translation_limits(ns - 1, None), pytest.raises(TranslationTooLarge) as err:
            ltlf_to_symbolic(f)
        assert err.value.what == "states"
        with translation_limits(None, es - 1), pytest.raises(TranslationTooLarge) as err:
            ltlf_to_symbolic(f)
        assert err.value.what == "edges"


def _passes(f, max_states, max_edges) -> bool:
    try:
        with translation_limits(max_states, max_edges):
            ltlf_to_symbolic(f)
    except TranslationTooLarge:
        return False
    return True


def test_the_bdd_route_never_returns_more_edges_than_its_limit() -> None:
    f = read_formula("F a | G d")
    with on_diagrams(False):
        e = ltlf_to_symbolic(f).n_edges
        assert e == 9
        with translation_limits(None, e - 1), pytest.raises(TranslationTooLarge):
            ltlf_to_symbolic(f)


def test_the_diagram_route_never_returns_more_edges_than_its_limit() -> None:
    f = read_formula("F a | G d")
    with on_diagrams(True):
        e = ltlf_to_symbolic(f).n_edges
        with translation_limits(None, e - 1), pytest.raises(TranslationTooLarge):
            ltlf_to_symbolic(f)


def test_explicit_table_on_diagrams_is_the_bdd_one_over_a_few_letters() -> None:
    f = read_formula("(G(a -> F b) & G(c -> F d)) | F(a & X c)")
    atoms = ["a", "b", "c", "d"]
    with on_diagrams(False):
        want = ltlf_to_symbolic(f, [*atoms, "e"])
    with on_diagrams(True):
        got = ltlf_to_symbolic(f, [*atoms, "e"])
    assert isinstance(got.edges, diagrams.DiagramEdges)
    letters = list(powerset_alphabet([*atoms, "e"]))[::-3]
    letters.append(frozenset({"a", "zz_not_an_atom"}))  # a letter with a foreign atom
    assert np.array_equal(sym.explicit_table(got, letters), sym.explicit_table(want, letters))


def test_explicit_table_on_diagrams_does_not_build_the_guards() -> None:
    f = read_formula("G(a -> F b) & G(c -> F d)")
    with on_diagrams(True):
        d = ltlf_to_symbolic(f)
    assert isinstance(d.edges, diagrams.DiagramEdges)
    sym.explicit_table(d, powerset_alphabet(d.atoms))
    assert d.edges._built is None


@settings(max_examples=150, deadline=None)
@given(formula_and_atoms(), formula_and_atoms(), formula_and_atoms())
def test_three_way_combine_equivalent_and_limits_with_diagram_operands(c1, c2, c3) -> None:
    (f, a1), (g, a2), (h, a3) = c1, c2, c3
    sf, sg, sh = ltlf_to_symbolic(f, a1), ltlf_to_symbolic(g, a2), ltlf_to_symbolic(h, a3)
    alphabet = powerset_alphabet(sorted(set(a1) | set(a2) | set(a3)))

    def majority(m):
        return m.sum(axis=1) >= 2

    with on_diagrams(False):
        want = sym.combine([sf, sg, sh], majority)
    with on_diagrams(True):
        got = sym.combine([as_diagrams(sf), sg, as_rows(sh)], majority)
        pair = sym.intersection(sf, sg)
        assert sym.equivalent(pair, as_diagrams(sym.intersection(sf, sg)))
        assert sym.equivalent(as_diagrams(sf), sg) == sym.equivalent(sf, sg)
        with translation_limits(10**6, 10**7):
            limited = sym.union(as_diagrams(sf), sg)
    assert got.same_as(want)
    assert sym.to_explicit(got, alphabet).same_as(sym.to_explicit(want, alphabet))
    with on_diagrams(False):
        u = sym.union(sf, sg)
    assert limited.same_as(u) and limited.n_edges == u.n_edges


def test_deeper_random_formulas_on_both_routes() -> None:
    """Whole translations (products of products) of deeper random formulas over 7 atoms:
    the same DFA, edge order and edge count on diagrams as on BDDs."""
    rng = random.Random(2026)
    atoms = list("abcdefg")
    for _ in range(250):
        f = random_formula(rng, atoms, rng.randint(5, 7))
        with on_diagrams(False):
            want = ltlf_to_symbolic(f)
        if want.n_states > 500:
            continue
        with on_diagrams(True):
            got = ltlf_to_symbolic(f)
        assert got.same_as(want) and want.same_as(got), str(f)
        assert got.n_edges == want.n_edges, str(f)
        assert keys(got) == keys(want), str(f)
