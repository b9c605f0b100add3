"""The weighted-sum solver: optimality, Pareto optimality, evaluation, and the garden."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog

from prefc.base.diagnostics import PrefcError
from prefc.mdp.explicit import ExplicitMDP
from prefc.planning.evaluate import pareto_filter
from prefc.planning.objectives import membership, objective_sets
from prefc.planning.plan import improper_states, make_plan
from prefc.planning.product import build_product
from prefc.planning.weighted import solve
from prefc.planning.weights import random_weights
from prefc.preference.pdfa import PDFA, GoalInfo
from tests.conftest import EXAMPLES
from tests.random_models import LETTERS, random_mdp, random_pdfa


def brute_force(product, objectives):
    """Value vector of every deterministic memoryless policy (dense absorbing-chain solve)."""
    term = product.is_terminal()
    nt = np.flatnonzero(~term)
    counts = np.diff(product.row_starts)[nt]
    T = product.transitions.toarray()
    memb = membership(objectives, product.n_nodes)
    R_obj = memb[product.terminal_node]  # (n_term, k)
    x0 = int(np.searchsorted(nt, product.initial))
    out, choices = [], []
    for pick in itertools.product(*[range(c) for c in counts]):
        rows = product.row_starts[nt] + np.array(pick, dtype=np.int64)
        P = T[rows]
        Q, R = P[:, nt], P[:, product.terminal_states]
        absorb = np.linalg.solve(np.eye(nt.size) - Q, R)[x0]
        out.append(absorb @ R_obj)
        choices.append(rows)
    return np.array(out), choices


def lp_dominance_gap(vertices, v):
    """max Σ t with Σ λ_j vertices_j ≥ v + t, t ≥ 0, λ in the simplex; 0 iff v is Pareto."""
    u, k = vertices.shape
    c = np.concatenate([np.zeros(u), -np.ones(k)])
    A_ub = np.hstack([-vertices.T, np.eye(k)])
    res = linprog(c, A_ub=A_ub, b_ub=-v, A_eq=np.concatenate([np.ones(u), np.zeros(k)])[None],
                  b_eq=[1.0], bounds=[(0, None)] * (u + k), method="highs")
    assert res.status == 0
    return -res.fun


def policy_value(product, objectives, rows):
    """Exact value vector of a returned policy (rows -1 at unreached states: fill with any)."""
    rows = np.where(rows >= 0, rows, product.row_starts[:-1])
    term = product.is_terminal()
    nt = np.flatnonzero(~term)
    P = product.transitions.toarray()[rows[nt]]
    absorb = np.linalg.solve(np.eye(nt.size) - P[:, nt], P[:, product.terminal_states])
    x0 = int(np.searchsorted(nt, product.initial))
    return absorb[x0] @ membership(objectives, product.n_nodes)[product.terminal_node]


weights_st = st.lists(st.sampled_from([0.0, 0.0, 0.1, 0.25, 0.5, 1.0]), min_size=3, max_size=3)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10_000), cyclic=st.booleans(),
       ws=st.lists(weights_st, min_size=1, max_size=4))
def test_matches_brute_force_and_is_pareto(seed, cyclic, ws):
    mdp = random_mdp(seed, n=4, max_actions=2, cyclic=cyclic)
    pdfa = random_pdfa(seed, n_q=2, n_nodes=3)
    product = build_product(mdp, pdfa)
    objectives = objective_sets(product.n_nodes, product.node_edges, "strong")
    if not objectives or np.prod(np.diff(product.row_starts)[~product.is_terminal()]) > 1024:
        return
    k = len(objectives)
    W = np.array([(w * 2)[:k] for w in ws])
    W = W[W.sum(axis=1) > 0]
    if W.size == 0:
        return
    vertices, _ = brute_force(product, objectives)
    res = solve(product, objectives, W, refine="auto")
    assert res.stats["acyclic"] == (not cyclic) or cyclic
    for i, w in enumerate(W):
        best = float((vertices @ w).max())
        assert res.optimum[i] == pytest.approx(best, abs=1e-9)
        v = policy_value(product, objectives, res.policies[res.policy_index[i]])
        assert np.allclose(v, res.values[i], atol=1e-9)
        assert float(w @ v) == pytest.approx(best, abs=1e-9)
        assert lp_dominance_gap(vertices, res.values[i]) <= 1e-7
        assert np.isclose(res.outcomes[i].sum(), 1.0)
    assert res.nondominated and res.certified.all()


def zero_weight_trap():
    """s0: 'a' → s⊥ outcome node 1 only;  'b' → s⊥ via a letter giving nodes 1 AND 2.

    With objectives Z0 = {node1}, Z1 = {node2} and weight (1, 0) both actions are optimal,
    but only 'b' is Pareto optimal. Letter of s1 moves the PDFA from q0 to q1.
    """
    T = sp.csr_matrix(np.array([[0, 0, 1.0], [0, 1.0, 0], [0, 0, 1.0]]))
    mdp = ExplicitMDP(T, np.array([0, 2, 3, 3]), np.array([0, 1, 0], np.int32),
                      ("a", "b"), 0, 2, np.array([0, 1, -1], np.int32), LETTERS[:2], ("a",))
    # nodes: 0 (worst), 1, 2 incomparable above 0; q0 → node 1, q1 → node 2
    pdfa = PDFA(("a", "b"), LETTERS, (GoalInfo("x", "x", ("x",)),),
                np.array([[0, 1, 1], [1, 1, 1]], np.int32), 0,
                (frozenset(), frozenset()), np.array([1, 2], np.int32),
                tuple(frozenset({frozenset({i})}) for i in range(3)), ((0, 1), (0, 2)))
    return mdp, pdfa


def test_zero_weight_is_refined():
    mdp, pdfa = zero_weight_trap()
    product = build_product(mdp, pdfa)
    objectives = [frozenset({1}), frozenset({1, 2})]
    # 'a' ends in node 1 (values [1, 1]); 'b' goes through s1 and ends in node 2: [0, 1].
    # weight (0, 1): both optimal; Pareto optimal only 'a'.
    res = solve(product, objectives, np.array([[0.0, 1.0]]), refine="auto")
    assert res.values[0].tolist() == [1.0, 1.0]
    assert res.stats["refined"] == 1 and res.certified.all()
    plain = solve(product, objectives, np.array([[0.0, 1.0]]), refine="none")
    assert plain.optimum[0] == pytest.approx(1.0)
    assert not plain.certified[0]  # a zero weight alone certifies nothing


def test_improper_model_rejected():
    # s0 --loop--> s0 (prob 1) or --stop--> s⊥: the loop is an end component
    T = sp.csr_matrix(np.array([[1.0, 0], [0, 1.0]]))
    mdp = ExplicitMDP(T, np.array([0, 2, 2]), np.array([0, 1], np.int32), ("loop", "stop"),
                      0, 1, np.array([0, -1], np.int32), LETTERS[:1], ())
    pdfa = random_pdfa(0, n_q=1, n_nodes=2)
    product = build_product(mdp, pdfa)
    assert improper_states(product).tolist() == [0]
    with pytest.raises(PrefcError) as exc:
        solve(product, [frozenset({0})], np.array([[1.0]]))
    assert exc.value.diagnostics[0].code == "E0507"


def test_proper_cyclic_has_no_improper_states():
    for seed in range(5):
        p = build_product(random_mdp(seed, n=5, cyclic=True), random_pdfa(seed))
        assert improper_states(p).size == 0


def test_bad_weights():
    mdp, pdfa = zero_weight_trap()
    product = build_product(mdp, pdfa)
    objectives = [frozenset({1}), frozenset({1, 2})]
    for w in ([[0.0, 0.0]], [[1.0, -1.0]], [[1.0, 2.0, 3.0]]):
        with pytest.raises(PrefcError) as exc:
            solve(product, objectives, np.array(w))
        assert exc.value.diagnostics[0].code == "E0601"


def test_random_weights_on_simplex():
    w = random_weights(3, 500, seed=7)
    assert w.shape == (500, 3) and np.allclose(w.sum(axis=1), 1) and (w > 0).all()
    assert np.array_equal(w, random_weights(3, 500, seed=7))


def test_pareto_filter():
    v = np.array([[1, 0], [0, 1], [0.5, 0.5], [0.4, 0.4]])
    assert pareto_filter(v).tolist() == [True, True, True, False]


# ---- the garden (paper, Case 1) ------------------------------------------------------------

TABLE3 = [  # garden-model.md: weights, values, outcomes p1..p4
    ([0.466, 0.412, 0.122], [0.110, 0.799, 0.291], [0.110, 0.689, 0.181, 0.020]),
    ([0.207, 0.484, 0.309], [0.201, 0.558, 0.633], [0.201, 0.357, 0.432, 0.010]),
    ([0.434, 0.339, 0.227], [0.241, 0.427, 0.798], [0.241, 0.186, 0.557, 0.016]),
    ([0.428, 0.223, 0.349], [0.239, 0.250, 0.980], [0.239, 0.011, 0.741, 0.009]),
]


@pytest.fixture(scope="module")
def garden():
    from prefc.compiler import compile_file

    c = compile_file(EXAMPLES / "garden.pref")
    product = build_product(c.mdp, c.pdfa)
    names = [c.pdfa.goals[next(iter(next(iter(n))))].name for n in c.pdfa.nodes]
    perm = [names.index(f"p{i}") for i in range(1, 5)]  # outcome columns in p1..p4 order
    return c, product, make_plan(product), perm


def test_garden_table3(garden):
    c, product, plan, perm = garden
    objectives = objective_sets(product.n_nodes, product.node_edges, "weak")
    names = [c.pdfa.goals[next(iter(next(iter(c.pdfa.nodes[n]))))].name for n in range(4)]
    assert [sorted(names[i] for i in o) for o in objectives] == [
        ["p1"], ["p1", "p2"], ["p1", "p3"]]
    res = solve(product, objectives, np.array([row[0] for row in TABLE3]), plan=plan)
    for i, (_, values, outcomes) in enumerate(TABLE3):
        assert np.allclose(res.values[i], values, atol=0.006)
        assert np.allclose(res.outcomes[i][perm], outcomes, atol=0.006)
    assert res.nondominated


@pytest.mark.parametrize("order", ["weak", "strong", "weak*"])
def test_garden_uniform_weights(garden, order):
    _, product, plan, perm = garden
    objectives = objective_sets(product.n_nodes, product.node_edges, order)
    k = len(objectives)
    res = solve(product, objectives, np.full((1, k), 1.0 / k), plan=plan)
    assert np.allclose(res.outcomes[0][perm], [0.241, 0.053, 0.699, 0.007], atol=0.006)


def test_garden_many_weights_nondominated(garden):
    _, product, plan, _ = garden
    objectives = objective_sets(product.n_nodes, product.node_edges, "weak")
    W = np.vstack([random_weights(3, 60, seed=3), [[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0]]])
    res = solve(product, objectives, W, plan=plan)
    assert res.nondominated and res.certified.all()
    assert res.stats["max_mass_error"] < 1e-9
    assert pareto_filter(res.values).all()
    # each policy's value is at least as good for its weight as every other returned policy's
    scores = W @ res.values.T
    assert (np.diag(scores) >= scores.max(axis=1) - 1e-9).all()


@pytest.mark.parametrize("cyclic", [False, True])
def test_threads_do_not_change_the_answer(cyclic: bool) -> None:
    """Weight chunks solved by several threads give the one-thread result, bit for bit."""
    mdp = random_mdp(11, n=12, max_actions=4, cyclic=cyclic)
    product = build_product(mdp, random_pdfa(11))
    objectives = objective_sets(product.n_nodes, product.node_edges, "weak")
    if not objectives:
        pytest.skip("no objective")
    W = random_weights(len(objectives), 300, seed=2)
    W[:7, 0] = 0.0  # columns that need the lexicographic refinement too
    one = solve(product, objectives, W, chunk=16, workers=1)
    many = solve(product, objectives, W, chunk=16, workers=3)
    for name in ("policy_index", "policies", "values", "outcomes", "optimum", "certificates",
                 "certified"):
        assert np.array_equal(getattr(one, name), getattr(many, name)), name
    assert one.nondominated == many.nondominated
