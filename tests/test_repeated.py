"""The product without its repeated choices (a row equal to an earlier row of its state) has
the same weighted-sum optima and, mapped back, the same policies (ties go to the first row)."""

from __future__ import annotations

import numpy as np
import pytest

from prefc.compiler import Options, compile_file
from prefc.planning.objectives import objective_sets
from prefc.planning.product import build_product
from prefc.planning.repeated import drop_repeated_choices
from prefc.planning.weighted import solve
from prefc.planning.weights import random_weights
from tests.conftest import EXAMPLES


@pytest.fixture(scope="module")
def garden():
    compiled = compile_file(EXAMPLES / "garden.pref", Options(overrides={"BATTERY": "7"}))
    return build_product(compiled.mdp, compiled.pdfa)


def local_actions(product, policies: np.ndarray) -> np.ndarray:
    return np.where(policies >= 0, policies - product.row_starts[:-1], -1)


@pytest.mark.parametrize("order", ["weak", "strong"])
def test_same_optima_and_policies_without_repeated_choices(garden, order) -> None:
    objectives = objective_sets(garden.n_nodes, garden.node_edges, order)
    rep = drop_repeated_choices(garden)
    assert rep is not None and rep.product.n_choices < 0.9 * garden.n_choices
    assert rep.product.n_states == garden.n_states
    # no state keeps two equal rows, and every kept row is a row of the original
    T = rep.product.transitions
    owner = rep.product.choice_state()
    rows = {(int(s), tuple(T.indices[T.indptr[r]:T.indptr[r + 1]]),
             tuple(T.data[T.indptr[r]:T.indptr[r + 1]])) for r, s in enumerate(owner)}
    assert len(rows) == rep.product.n_choices
    orig_rows = garden.row_starts[owner] + rep.original_local
    assert (garden.transitions[orig_rows] != T).nnz == 0
    W = np.vstack([random_weights(len(objectives), 40, seed=5), np.eye(len(objectives))])
    full, reduced = solve(garden, objectives, W), solve(rep.product, objectives, W)
    assert np.array_equal(full.optimum, reduced.optimum)
    assert np.array_equal(full.values, reduced.values)
    mapped = rep.original_actions(local_actions(rep.product, reduced.policies))
    assert np.array_equal(mapped[reduced.policy_index],
                          local_actions(garden, full.policies)[full.policy_index])
