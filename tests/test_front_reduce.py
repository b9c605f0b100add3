"""The front on the product without its determined states equals the front on the full one,
and the completed vertex policies have the reported values and outcomes on the full product."""

from __future__ import annotations

import numpy as np
import pytest

import prefc.planning.front as front_module
from prefc.compiler import Options, compile_file
from prefc.planning.evaluate import evaluate
from prefc.planning.front import pareto_front
from prefc.planning.objectives import membership, objective_sets
from prefc.planning.plan import make_plan
from prefc.planning.product import build_product
from prefc.planning.reduce import reduce_determined
from prefc.planning.repeated import drop_repeated_choices
from tests.conftest import EXAMPLES


@pytest.fixture(scope="module")
def garden():
    compiled = compile_file(EXAMPLES / "garden.pref",
                            Options(overrides={"BATTERY": "7", "slip": "true"}))
    return build_product(compiled.mdp, compiled.pdfa)


def outcomes_on_full(product, front) -> np.ndarray:
    plan = make_plan(product)
    act = np.where(front.actions >= 0, front.actions, 0).T.astype(np.int64)
    act[product.terminal_states] = -1
    _, dist, group = evaluate(product, plan, act)
    out = np.zeros((product.n_nodes, dist.shape[1]))
    np.add.at(out, product.terminal_node, dist)
    return out.T[group]


@pytest.mark.parametrize("order", ["weak", "strong", "weak*"])
def test_reduced_front_is_the_full_front(garden, order, monkeypatch) -> None:
    objectives = objective_sets(garden.n_nodes, garden.node_edges, order)
    red = reduce_determined(garden, make_plan(garden), objectives)
    assert red is not None and red.product.n_states < 0.8 * garden.n_states
    front = pareto_front(garden, objectives)
    assert front.exact and front.stats["reduced_states"] == red.product.n_states
    assert front.objectives == objectives
    with monkeypatch.context() as m:
        m.setattr(front_module, "reduce_determined", lambda *a: None)
        full = pareto_front(garden, objectives)
    assert "reduced_states" not in full.stats
    assert front.values.shape == full.values.shape
    assert np.abs(front.values - full.values).max() <= 1e-9
    # the same facets (each full facet supports the reduced vertices at the same offset)
    assert front.normals.shape == full.normals.shape
    assert np.abs((front.values @ full.normals.T).max(axis=0) - full.offsets).max() <= 1e-9
    # the completed policies have exactly these outcomes and values on the full product
    out = outcomes_on_full(garden, front)
    assert np.abs(out - front.outcomes).max() <= 1e-9
    memb = membership(objectives, garden.n_nodes)
    assert np.abs(front.outcomes @ memb - front.values).max() <= 1e-9
    assert np.allclose(front.outcomes.sum(axis=1), 1.0)


def test_nothing_to_reduce_on_a_trivial_initial_state(garden) -> None:
    objectives = objective_sets(garden.n_nodes, garden.node_edges, "weak")
    # the boundary of the reduced product is never its initial state
    red = reduce_determined(garden, make_plan(garden), objectives)
    assert red is not None
    assert red.product.initial not in set(red.product.terminal_states.tolist())
    assert red.boundary_outcomes.shape[1] == garden.n_nodes
    assert np.allclose(red.boundary_outcomes.sum(axis=1), 1.0)


def test_repeated_choices_map_back_to_their_original_rows(garden) -> None:
    """Every local action (and -1) of the product without repeated choices maps to the
    original local action of the same row, for many policies at once (blocked gather)."""
    rep = drop_repeated_choices(reduce_determined(
        garden, make_plan(garden), objective_sets(garden.n_nodes, garden.node_edges,
                                                  "weak")).product)
    assert rep is not None
    counts = np.diff(rep.product.row_starts)
    rng = np.random.default_rng(3)
    actions = (rng.integers(0, 60, (77, counts.size)) % np.maximum(counts, 1)).astype(np.int8)
    actions[:, counts == 0] = -1
    actions[rng.random(actions.shape) < 0.1] = -1
    mapped = rep.original_actions(actions, block=8)
    rows = rep.product.row_starts[:-1] + np.maximum(actions, 0)
    want = np.where(actions >= 0, rep.original_local[np.minimum(rows, counts.sum() - 1)], -1)
    assert np.array_equal(mapped, want)
    assert mapped.dtype == np.int8
    # the mapped rows are the same transition rows in the original product
    s, a = np.nonzero(mapped.T >= 0)
    orig = rep.original.row_starts[s] + mapped.T[s, a]
    red = rep.product.row_starts[s] + actions.T[s, a]
    assert (rep.original.transitions[orig[:500]] != rep.product.transitions[red[:500]]).nnz == 0
