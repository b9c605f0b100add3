"""Minimisation of guarded edges all states at once (``prefc.logic.partition``) against the
worklist refinement, and the whole translation with it against the explicit one."""

from __future__ import annotations

from contextlib import contextmanager

import numpy as np
from hypothesis import given, settings

from prefc.logic import symbolic as sym
from prefc.logic.alphabet import powerset_alphabet
from prefc.logic.families import gfand
from prefc.logic.guards import SPACE
from prefc.logic.partition import FlatEdges, exact_blocks
from prefc.logic.progression import ltlf_to_dfa_by_letters
from prefc.logic.symbolic_progression import ltlf_to_symbolic
from tests.test_symbolic import formula_and_atoms, formulas


def _same_partition(a: np.ndarray, b: np.ndarray) -> bool:
    """Equal as equivalence relations (block ids aside)."""
    pairs = set(zip(a.tolist(), b.tolist(), strict=True))
    return len(pairs) == len(set(a.tolist())) == len(set(b.tolist()))


def _unminimised_product(f, g, atoms):
    a, b = ltlf_to_symbolic(f, atoms), ltlf_to_symbolic(g, atoms)
    comps, edges = sym.product_reach_symbolic([a, b])
    out = (a.accepting[comps[:, 0]].astype(int) * 2 + b.accepting[comps[:, 1]]).tolist()
    return edges, out


@settings(max_examples=150, deadline=None)
@given(formula_and_atoms(), formula_and_atoms())
def test_vectorised_refinement_is_the_worklist_partition(c1, c2) -> None:
    (f, a1), (g, a2) = c1, c2
    edges, out = _unminimised_product(f, g, sorted(set(a1) | set(a2)))
    want = sym.moore_blocks(edges, out)  # no space: the worklist
    start = np.unique(np.asarray(out), return_inverse=True)[1].reshape(-1)
    got = exact_blocks(FlatEdges(edges, SPACE), start.astype(np.int64))
    assert _same_partition(got, want)


@contextmanager
def arrays_always():
    """Every minimisation and product on arrays, however small."""
    old = sym.VECTORISED_FROM, sym.FLAT_FROM
    sym.VECTORISED_FROM = sym.FLAT_FROM = 0
    try:
        yield
    finally:
        sym.VECTORISED_FROM, sym.FLAT_FROM = old


@settings(max_examples=200, deadline=None)
@given(case=formula_and_atoms())
def test_translation_on_arrays_is_the_explicit_one(case) -> None:
    f, atoms = case
    with arrays_always():
        got = ltlf_to_symbolic(f, atoms)
    alphabet = powerset_alphabet(atoms)
    want = ltlf_to_dfa_by_letters(f, alphabet)
    assert sym.to_explicit(got, alphabet).same_as(want), str(f)
    assert got.n_states == want.n_states
    assert got.same_as(ltlf_to_symbolic(f, atoms))  # numbered as without arrays


@settings(max_examples=80, deadline=None)
@given(formula_and_atoms(), formula_and_atoms())
def test_boolean_operations_on_arrays_are_the_loops_ones(c1, c2) -> None:
    (f, a1), (g, a2) = c1, c2
    atoms = sorted(set(a1) | set(a2))
    sf, sg = ltlf_to_symbolic(f, atoms), ltlf_to_symbolic(g, atoms)
    for op in (sym.intersection, sym.union, sym.iff):
        want = op(sf, sg)
        with arrays_always():
            got = op(sf, sg)
            loose = op(sf, sg, canonical=False)
        assert got.same_as(want)
        assert sym.equivalent(loose, want) and loose.n_states == want.n_states


def test_large_products_are_minimised_all_at_once() -> None:
    """GFand(10): 2^9 + 1 states; from the state owing the set S of F-goals, one edge per
    subset of S (the goals met) and one into the rejecting sink (!p1): 3^9 + 2^9 + 1
    guarded edges, above the threshold."""
    d = ltlf_to_symbolic(gfand(10))
    assert d.n_states == 2**9 + 1
    assert d.n_edges == 3**9 + 2**9 + 1 >= sym.VECTORISED_FROM


@settings(max_examples=80, deadline=None)
@given(formula_and_atoms(), formulas(["u", "v", "w"]))
def test_products_over_disjoint_atoms_on_arrays_are_the_loops_ones(c1, g) -> None:
    """Disjoint atoms: the letter keys of the product's edges come from the parts'."""
    f, _ = c1
    sf, sg = ltlf_to_symbolic(f), ltlf_to_symbolic(g)
    for op in (sym.intersection, sym.union, sym.iff):
        want = op(sf, sg)
        with arrays_always():
            got = op(sf, sg)
        assert got.same_as(want), (str(f), str(g))
