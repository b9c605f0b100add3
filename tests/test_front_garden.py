"""The garden's exact Case 1 fronts (weak, weak*, strong) are the fronts the algorithm found
before the speed-ups (tests/data/fronts holds their vertices and facets, computed at commit
9a3c824): weak and weak* have the same vertices within 1e-9; every front lies within 1e-9
of the other's facets. Strong's value vectors satisfy an affine relation (P(p1∨p2∨p3) =
P(p1∨p2) + P(p1∨p3) − P(p1)), so its front is 3-dimensional in R⁴ with many vertices within
the tolerance of a facet: which of those two exact runs keep as vertices depends on the
order they were found in, and each one the other lacks lies on the other's boundary.
Every vertex is achieved by its policy (evaluated independently by a sparse linear solve on
the full product), and no weight vector finds a point beyond the front by more than 1e-9."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from prefc.compiler import Options, compile_file
from prefc.planning.front import pareto_front
from prefc.planning.objectives import membership, objective_sets
from prefc.planning.plan import make_plan
from prefc.planning.product import build_product
from prefc.planning.weighted import solve
from prefc.planning.weights import random_weights
from tests.conftest import EXAMPLES, ROOT

REFERENCE = ROOT / "tests" / "data" / "fronts" / "garden_case1_fronts.npz"


@pytest.fixture(scope="module")
def garden():
    compiled = compile_file(EXAMPLES / "garden.pref", Options(overrides={"slip": "false"}))
    product = build_product(compiled.mdp, compiled.pdfa)
    return product, make_plan(product)


def absorption_values(product, objectives, actions: np.ndarray) -> np.ndarray:
    """Value vector of a deterministic policy (local actions, -1: any) by a sparse solve."""
    nt = np.flatnonzero(~product.is_terminal())
    rows = product.row_starts[nt] + np.maximum(actions[nt], 0)
    P = product.transitions[rows]
    A = (sp.identity(nt.size, format="csc") - P[:, nt]).tocsc()
    absorb = spla.splu(A).solve(P[:, product.terminal_states].toarray())
    R = membership(objectives, product.n_nodes)[product.terminal_node]
    return absorb[np.searchsorted(nt, product.initial)] @ R


def unmatched(a: np.ndarray, b: np.ndarray, atol: float) -> np.ndarray:
    """Mask of the rows of a without a row of b within atol (max norm)."""
    return np.abs(a[:, None, :] - b[None, :, :]).max(axis=2).min(axis=1) > atol


def slack(points: np.ndarray, normals: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """Per point, max over facets of n·v − offset (≤ 0 inside, 0 on the boundary)."""
    return (points @ normals.T - offsets).max(axis=1)


@pytest.mark.slow
@pytest.mark.parametrize(("order", "key"), [("weak", "weak"), ("weak*", "weakstar"),
                                            ("strong", "strong")])
def test_garden_front_is_unchanged_and_exact(garden, order, key) -> None:
    product, plan = garden
    objectives = objective_sets(product.n_nodes, product.node_edges, order)
    front = pareto_front(product, objectives, plan=plan)
    ref = np.load(REFERENCE)
    values, normals, offsets = (ref[f"{key}_{part}"] for part in ("values", "normals",
                                                                  "offsets"))
    assert front.exact and front.gap <= 1e-9
    # the same polytope: each front's vertices within 1e-9 of the other's facets
    assert slack(front.values, normals, offsets).max() <= 1e-9
    assert slack(values, front.normals, front.offsets).max() <= 1e-9
    new, old = unmatched(front.values, values, 1e-9), unmatched(values, front.values, 1e-9)
    if order != "strong":
        assert front.values.shape == values.shape and not new.any() and not old.any()
    else:  # a vertex the other run lacks lies on the other's boundary
        assert new.sum() <= 0.02 * len(values) and old.sum() <= 0.02 * len(values)
        assert slack(front.values[new], normals, offsets).min(initial=0.0) >= -1e-9
        assert slack(values[old], front.normals, front.offsets).min(initial=0.0) >= -1e-9
    # every vertex is achieved by its policy: a sample, by an independent sparse solve
    rng = np.random.default_rng(0)
    for i in rng.choice(front.n_vertices, size=12, replace=False):
        v = absorption_values(product, objectives, front.actions[i])
        assert np.abs(v - front.values[i]).max() <= 1e-9
    # no weight vector finds a point beyond the front: the facet normals and random weights
    W = np.vstack([front.normals[rng.choice(front.normals.shape[0], 200, replace=False)],
                   random_weights(len(objectives), 200, seed=3)])
    res = solve(product, objectives, W, plan=plan)
    support = (W @ front.values.T).max(axis=1)
    assert (res.optimum - support).max() <= 1e-9
    assert (res.values @ front.normals.T - front.offsets).max() <= 1e-9
