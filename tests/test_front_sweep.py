"""The front's sweep on an acyclic plan takes the values of a weight chunk first and makes
actions only for the rows that beat their facet (prefc.planning.backward): the same optima,
the same policies, and for the same rows, as the weighted sums that make every policy."""

from __future__ import annotations

import numpy as np
import pytest

from prefc.compiler import Options, compile_file
from prefc.planning.backward import level_actions, level_values
from prefc.planning.objectives import membership, objective_sets
from prefc.planning.plan import make_plan
from prefc.planning.product import build_product
from prefc.planning.weighted import act_dtype, bellman, solve, sweep
from prefc.planning.weights import random_weights
from tests.conftest import EXAMPLES


@pytest.fixture(scope="module")
def garden():
    compiled = compile_file(EXAMPLES / "garden.pref", Options(overrides={"BATTERY": "7"}))
    product = build_product(compiled.mdp, compiled.pdfa)
    return product, make_plan(product)


def local(product, policies: np.ndarray) -> np.ndarray:
    return np.where(policies >= 0, policies - product.row_starts[:-1], -1)


@pytest.mark.parametrize("order", ["weak", "strong"])
def test_sweep_policies_are_the_weighted_sum_policies(garden, order) -> None:
    product, plan = garden
    assert plan.acyclic
    objectives = objective_sets(product.n_nodes, product.node_edges, order)
    k = len(objectives)
    W = np.vstack([random_weights(k, 150, seed=11), np.eye(k)])
    ref = solve(product, objectives, W, plan=plan)
    # offsets around the optimum: about half the rows beat theirs
    rng = np.random.default_rng(4)
    offsets = ref.optimum + rng.choice([-1e-3, -2e-9, 0.0, 1e-3], W.shape[0])
    res = sweep(product, objectives, W, offsets, 1e-9, plan=plan, chunk=16)
    assert np.array_equal(res.optimum, ref.optimum)  # bit for bit
    assert np.array_equal(res.improving, ref.optimum - offsets > 1e-9)
    assert 0 < res.improving.sum() < W.shape[0]
    assert np.array_equal(res.weights, W[res.improving])
    want = local(product, ref.policies)[ref.policy_index[res.improving]]
    assert np.array_equal(res.actions[res.policy_index], want)
    assert np.abs(res.values - ref.values[res.improving]).max() <= 1e-12
    assert res.certified.all()


def test_values_then_actions_equal_one_pass_on_both_level_paths(garden) -> None:
    """The distinct-row path and the blocked path give the actions and values of bellman."""
    product, plan = garden
    objectives = objective_sets(product.n_nodes, product.node_edges, "weak")
    R = membership(objectives, product.n_nodes)[product.terminal_node]
    W = random_weights(len(objectives), 24, seed=2)
    tol = np.full(W.shape[0], 1e-12)
    act_ref, V_ref, _ = bellman(product, plan, R @ W.T, None, tol)
    assert any(level.distinct[1] is not None for level in plan.levels)
    for blocked in (False, True):
        levels = plan.levels
        if blocked:
            levels = [type(lv)(**{**lv.__dict__, "_distinct": (lv.T, None)}) for lv in levels]
        V = np.zeros((product.n_states, W.shape[0]))
        V[product.terminal_states] = R @ W.T
        for level in levels:
            level_values(level, V)
        act = np.full(V.shape, -1, dtype=act_dtype(plan))
        for level in reversed(levels):  # any order: the values are final
            level_actions(level, V, tol, act)
        assert np.array_equal(V, V_ref) and np.array_equal(act, act_ref)
