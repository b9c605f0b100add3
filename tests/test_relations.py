"""Affine relations between the objectives, and the equivalent strictly positive weights the
front's sweep solves instead of refining a weight vector with a zero entry."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from prefc.planning.plan import make_plan
from prefc.planning.relations import MIN_SHARE, positive_equivalents, relations
from prefc.planning.weighted import solve, sweep
from prefc.planning.weights import random_weights
from tests.front_util import small_momdp

# the garden's strong order: {p1}, {p1,p2}, {p1,p3}, {p1,p2,p3} over the nodes p1..p4
STRONG = np.array([[1, 1, 1, 1], [0, 1, 0, 1], [0, 0, 1, 1], [0, 0, 0, 0]], dtype=float)


def test_the_strong_orders_inclusion_exclusion_is_found() -> None:
    H, c = relations(STRONG)
    assert H.shape == (1, 4)
    h = H[0] / H[0, 0]
    assert np.allclose(h, [1, -1, -1, 1]) and abs(c[0]) < 1e-12
    assert relations(STRONG[:, :3])[0].shape == (0, 3)  # weak: independent


def test_equivalent_weights_rank_every_distribution_alike() -> None:
    H, c = relations(STRONG)
    W = np.array([[1, 0, 0, 0], [0.5, 0, 0.5, 0.2], [0, 0.3, 0.3, 0.4], [0.2, 0.3, 0.3, 0.0]])
    Wp, shift, usable = positive_equivalents(W, H, c)
    assert usable.tolist() == [False, True, True, True]  # e1 has no positive equivalent
    assert (Wp[usable].min(axis=1) >= MIN_SHARE * Wp[usable].sum(axis=1)).all()
    v = np.random.default_rng(0).dirichlet(np.ones(4), 50) @ STRONG
    assert np.abs(v @ Wp.T - (v @ W.T + shift)).max() <= 1e-12


def test_equal_relation_entries_take_no_step() -> None:
    # each node in exactly two of three objectives: v1 + v2 + v3 = 2, h has equal entries
    M = np.array([[1, 1, 0], [1, 0, 1], [0, 1, 1]], dtype=float)
    H, c = relations(M)
    W = np.vstack([np.eye(3), np.full((1, 3), 1 / 3)])
    Wp, shift, _ = positive_equivalents(W, H, c)
    assert np.abs(Wp - W).max() <= 1e-12 and np.abs(shift).max() <= 1e-12


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 100_000), order=st.sampled_from(["weak", "strong", "weak*"]))
def test_sweep_optimum_is_the_weighted_sum_optimum(seed, order) -> None:
    case = small_momdp(seed, False, order)
    if case is None:
        return
    product, objectives = case
    plan = make_plan(product)
    W = random_weights(len(objectives), 12, seed=seed)
    W[:4, seed % len(objectives)] = 0.0  # rows with a zero entry
    W = np.vstack([W, np.eye(len(objectives))])
    ref = solve(product, objectives, W, plan=plan)
    res = sweep(product, objectives, W, np.full(W.shape[0], -np.inf), 1e-9, plan=plan)
    assert np.abs(res.optimum - ref.optimum).max() <= 1e-9
    assert res.improving.all() and res.certified.all()
    # each policy attains the optimum, and is optimal for its strictly positive certificate
    assert np.abs((res.weights * res.values).sum(axis=1) - ref.optimum).max() <= 1e-9
    assert (res.certificates > 0).all()
    best = solve(product, objectives, res.certificates, plan=plan)
    got = (res.certificates * res.values).sum(axis=1)
    assert np.abs(got - best.optimum).max() <= 1e-9
    # rows at or below their offset get no policy
    low = sweep(product, objectives, W, ref.optimum + 1e-6, 1e-9, plan=plan)
    assert not low.improving.any() and low.values.shape[0] == 0
