"""Large products on cube rows (``prefc.logic.cubes``) against the BDD-guarded products and
the explicit translation: the same minimal canonical DFAs, guards built only on demand."""

from __future__ import annotations

from contextlib import contextmanager

import numpy as np
import pytest
from hypothesis import given, settings

from prefc.logic import cube_pairs, cube_partition, cubes
from prefc.logic import symbolic as sym
from prefc.logic.alphabet import powerset_alphabet
from prefc.logic.budget import TranslationTooLarge, translation_limits
from prefc.logic.families import gfand, read_formula
from prefc.logic.ltlf import Formula
from prefc.logic.progression import ltlf_to_dfa_by_letters
from prefc.logic.symbolic_progression import ltlf_to_symbolic
from tests.test_symbolic import formula_and_atoms


@contextmanager
def products(on_cubes: bool):
    """Every product of two DFAs on arrays, however small: on cube rows or on BDDs."""
    old = sym.FLAT_FROM, sym.CUBES_UP_TO, sym.CUBES_PER_EDGE, sym.CUBES_SHARED
    sym.FLAT_FROM, sym.CUBES_UP_TO = 0, (cubes.MAX_ATOMS if on_cubes else -1)
    sym.CUBES_PER_EDGE = sym.CUBES_SHARED = float("inf")
    try:
        yield
    finally:
        sym.FLAT_FROM, sym.CUBES_UP_TO, sym.CUBES_PER_EDGE, sym.CUBES_SHARED = old


@settings(max_examples=150, deadline=None)
@given(formula_and_atoms(), formula_and_atoms())
def test_boolean_operations_on_cubes_are_the_bdd_ones(c1, c2) -> None:
    (f, a1), (g, a2) = c1, c2
    sf, sg = ltlf_to_symbolic(f, a1), ltlf_to_symbolic(g, a2)
    for op in (sym.intersection, sym.union, sym.iff):
        with products(on_cubes=False):
            want = op(sf, sg)
        with products(on_cubes=True):
            got = op(sf, sg)
            loose = op(sf, sg, canonical=False)
        assert isinstance(got.edges, cubes.LazyEdges)
        assert got.n_edges == want.n_edges  # counted on the rows, before any guard exists
        assert got.same_as(want), (str(f), str(g), op.__name__)
        assert loose.n_states == want.n_states
        assert sym.equivalent(loose, want)


@settings(max_examples=150, deadline=None)
@given(case=formula_and_atoms())
def test_translation_on_cubes_is_the_explicit_one(case) -> None:
    f, atoms = case
    with products(on_cubes=True):
        got = ltlf_to_symbolic(f, atoms)
    alphabet = powerset_alphabet(atoms)
    assert sym.to_explicit(got, alphabet).same_as(ltlf_to_dfa_by_letters(f, alphabet)), str(f)
    assert got.same_as(ltlf_to_symbolic(f, atoms))


@pytest.mark.parametrize("n", [5, 8, 10])
def test_gfand_on_cubes(n: int) -> None:
    with products(on_cubes=False):
        want = ltlf_to_symbolic(gfand(n))
    with products(on_cubes=True):
        got = ltlf_to_symbolic(gfand(n))
    assert isinstance(got.edges, cubes.LazyEdges)
    assert got.n_states == 2 ** (n - 1) + 1
    assert got.n_edges == 3 ** (n - 1) + 2 ** (n - 1) + 1 == want.n_edges
    assert got.edges.cubes.n_edges() == got.n_edges
    assert got.same_as(want)


def test_a_hash_that_merges_everything_is_corrected_exactly(monkeypatch) -> None:
    """No split by hash at all: the exact check finds every wrong merge."""
    f = read_formula("(a U b) & G (c -> X[!] d) & F (a & !c) & (F b | G !d)")
    with products(on_cubes=False):
        want = ltlf_to_symbolic(f)
    monkeypatch.setattr(cube_partition, "_refine", lambda block, *args: block)
    with products(on_cubes=True):
        got = ltlf_to_symbolic(f)
    assert got.same_as(want)


def test_exact_function_check() -> None:
    """Two disjoint complete DNFs over {a, b} (a is bit 1): a → 0, !a → 1, split differently."""
    one = (np.array([0, 1]), np.array([2, 0]), np.array([0, 2]))  # a; !a
    two = (np.array([0, 1, 1]), np.array([2, 1, 0]), np.array([0, 2, 3]))  # a; !a&b; !a&!b
    assert cube_partition.same_function(one, two)
    other = (np.array([0, 1, 0]), np.array([2, 1, 0]), np.array([0, 2, 3]))
    assert not cube_partition.same_function(one, other)


def test_the_limits_stop_a_product_on_cubes() -> None:
    with translation_limits(10_000, 1_000), pytest.raises(TranslationTooLarge) as err:
        ltlf_to_symbolic(gfand(10))
    assert err.value.what == "edges"
    with translation_limits(100, None), pytest.raises(TranslationTooLarge) as err:
        ltlf_to_symbolic(gfand(10))
    assert err.value.what == "states"


@pytest.mark.parametrize("text", ["G p1 & F p2 & F p3 & F p4 & F p5 & F p6",
                                  "G (F a & F b) & (a U (b | X[!] c)) & G (c -> F !a)"])
def test_product_rows_come_by_source(monkeypatch, text: str) -> None:
    rows = []
    for module, name in ((cubes, "product"), (cube_pairs, "pair_product")):
        def spy(*args, _product=module.__dict__[name], **kwargs):
            p = _product(*args, **kwargs)
            rows.append(p.src)
            return p

        monkeypatch.setattr(module, name, spy)
    with products(on_cubes=True):
        ltlf_to_symbolic(read_formula(text))
    assert rows and all((np.diff(src) >= 0).all() for src in rows)


def test_disjoint_atoms_keep_a_row_per_pair_of_edges() -> None:
    """GFand: conjuncts over disjoint atoms; a shared atom: rows of cubes."""
    with products(on_cubes=True):
        d = ltlf_to_symbolic(gfand(7))
        shared = ltlf_to_symbolic(read_formula("G (F a & F b) & (a U (b | X[!] c)) & F !a"))
    assert isinstance(d.edges.source, cube_pairs.PairEdges)
    assert isinstance(shared.edges.source, cubes.CubeEdges)
    cube_form = sym.SymbolicDFA(d.atoms, cubes.LazyEdges(d.edges.cubes, d.space),
                                d.accepting, d.initial, d.space)
    assert cube_form.same_as(d)  # the cubes of the pairs are their guards
    with products(on_cubes=False):
        assert d.same_as(ltlf_to_symbolic(gfand(7)))


@settings(max_examples=100, deadline=None)
@given(formula_and_atoms(), formula_and_atoms())
def test_products_over_disjoint_atoms_on_pairs_are_the_bdd_ones(c1, c2) -> None:
    """The second formula's atoms renamed apart: its products with the first run on pairs of
    edges, and their results feed further products (``a ∧ b ∧ a``)."""
    (f, a1), (g, a2) = c1, c2
    g = g.substitute({a: Formula("atom", (), "z" + a) for a in a2})
    sf, sg = ltlf_to_symbolic(f, a1), ltlf_to_symbolic(g, ["z" + a for a in a2])
    for op in (sym.intersection, sym.union, sym.iff):
        with products(on_cubes=False):
            want = op(op(sf, sg), sf)
        with products(on_cubes=True):
            inner = op(sf, sg)
            got = op(inner, sf)
        assert isinstance(inner.edges.source, cube_pairs.PairEdges)
        assert got.same_as(want), (str(f), str(g), op.__name__)


def test_cube_weight_is_the_sum_of_its_letters_weights() -> None:
    """``w`` of a cube factorises: it equals the sum over its letters (brute force), by a
    factor per atom (few cubes) and by byte tables (many) alike."""
    rng = np.random.default_rng(5)
    n = 10
    pos = rng.integers(0, 1 << n, 5000)
    neg = rng.integers(0, 1 << n, 5000) & ~pos
    xy = cube_partition.literal_weights(n)
    many = cube_partition.cube_weights(pos, neg, n, xy)
    few = cube_partition.cube_weights(pos[:50], neg[:50], n, xy)
    for k, (p, (x, y)) in enumerate(zip(cube_partition.PRIMES.tolist(), xy, strict=True)):
        assert (many[k][:50] == few[k]).all()
        for c in range(50):
            total = 0
            for letter in range(1 << n):
                if letter & int(pos[c]) == int(pos[c]) and not letter & int(neg[c]):
                    term = 1
                    for i in range(n):
                        term = term * (x[i] if letter >> (n - 1 - i) & 1 else y[i]) % p
                    total = (total + term) % p
            assert int(many[k][c]) == total
