"""The outer approximation bounds every achievable vector (so it may certify facets)."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from prefc.planning.front import outer_bounds
from prefc.planning.weighted import solve
from prefc.planning.weights import random_weights
from tests.front_util import all_policy_values, small_momdp


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 100_000), n_solved=st.integers(1, 6))
def test_outer_bound_is_above_every_policy(seed, n_solved):
    case = small_momdp(seed, False, "weak")
    if case is None:
        return
    product, objectives = case
    k = len(objectives)
    W = np.vstack([np.eye(k), random_weights(k, n_solved, seed=seed)])
    res = solve(product, objectives, W)
    opt = np.maximum(res.optimum, (W * res.values).sum(axis=1))
    allv, _ = all_policy_values(product, objectives)
    lo = allv.min(axis=0) - 1.0
    normals = random_weights(k, 20, seed=seed + 1)
    bound = outer_bounds([(W, opt)], lo, res.values, normals)
    assert (bound >= (allv @ normals.T).max(axis=0) - 1e-12).all()
    # and it is tight in the solved directions
    again = outer_bounds([(W, opt)], lo, res.values, W)
    assert np.allclose(again, opt, atol=1e-9)
