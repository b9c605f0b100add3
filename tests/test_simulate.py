"""Monte Carlo simulation on the original MDP with PDFA memory, and the policy file."""

from __future__ import annotations

import json

import numpy as np
import pytest

from prefc.api import save_policy
from prefc.base.diagnostics import PrefcError
from prefc.cli.render import solve_table
from prefc.export.documents import policy_document, solve_document
from prefc.planning.momdp import MOMDP
from prefc.planning.objectives import objective_sets
from prefc.planning.policy import Policy, load_policy
from prefc.planning.product import build_product
from prefc.planning.simulate import simulate, wilson
from prefc.planning.weighted import solve
from prefc.planning.weights import random_weights
from tests.conftest import EXAMPLES
from tests.random_models import random_mdp, random_pdfa


@pytest.mark.parametrize("cyclic", [False, True])
def test_simulation_agrees_with_exact(cyclic):
    for seed in range(6):
        mdp = random_mdp(seed, n=6, cyclic=cyclic)
        pdfa = random_pdfa(seed)
        product = build_product(mdp, pdfa)
        objectives = objective_sets(product.n_nodes, product.node_edges, "weak")
        if not objectives:
            continue
        res = solve(product, objectives, random_weights(len(objectives), 3, seed))
        for i in range(3):
            pol = Policy.from_rows(product, res.policies[res.policy_index[i]])
            sim = simulate(mdp, pdfa, product, pol, runs=4000, seed=seed * 10 + i)
            assert sim.counts.sum() == 4000
            se = np.sqrt(np.maximum(res.outcomes[i] * (1 - res.outcomes[i]), 1e-12) / 4000)
            assert (np.abs(sim.frequencies - res.outcomes[i]) <= 4 * se + 1e-12).all()
            assert sim.agrees(res.outcomes[i])


def test_simulation_is_seeded():
    mdp, pdfa = random_mdp(3, n=6, cyclic=True), random_pdfa(3)
    product = build_product(mdp, pdfa)
    res = solve(product, [frozenset({0})], np.array([[1.0]]))
    pol = Policy.from_rows(product, res.policies[0])
    a = simulate(mdp, pdfa, product, pol, runs=500, seed=11)
    b = simulate(mdp, pdfa, product, pol, runs=500, seed=11)
    assert np.array_equal(a.counts, b.counts) and a.mean_steps == b.mean_steps


def test_missing_action_reported():
    mdp, pdfa = random_mdp(1, n=5), random_pdfa(1)
    product = build_product(mdp, pdfa)
    empty = Policy(np.zeros(product.n_choices))
    with pytest.raises(PrefcError) as exc:
        simulate(mdp, pdfa, product, empty, runs=10)
    assert exc.value.diagnostics[0].code == "E0603"


def test_wilson_interval():
    lo, hi = wilson(np.array([0, 50, 100]), 100)
    assert lo[0] == pytest.approx(0, abs=1e-12) and 0 < hi[0] < 0.05
    assert lo[1] < 0.5 < hi[1]
    assert hi[2] == pytest.approx(1.0) and lo[2] > 0.95


@pytest.fixture(scope="module")
def garden():
    from prefc.compiler import compile_file

    c = compile_file(EXAMPLES / "garden.pref")
    product = build_product(c.mdp, c.pdfa)
    objectives = objective_sets(product.n_nodes, product.node_edges, "weak")
    res = solve(product, objectives, np.full((1, 3), 1 / 3))
    return c, product, objectives, res


def test_garden_simulation(garden):
    c, product, _, res = garden
    pol = Policy.from_rows(product, res.policies[res.policy_index[0]])
    sim = simulate(c.mdp, c.pdfa, product, pol, runs=20_000, seed=1)
    assert sim.agrees(res.outcomes[0], sigmas=4.0)
    assert 0 < sim.mean_steps <= 13


def test_policy_file_round_trip(garden, tmp_path):
    c, product, _objectives, res = garden
    rows = res.policies[res.policy_index[0]]
    doc = policy_document(product, c.mdp, Policy.from_rows(product, rows), spec="garden",
                          order="weak",
                          objectives=[["p1"], ["p1", "p2"], ["p1", "p3"]],
                          weights=res.weights[0].tolist(), values=res.values[0].tolist())
    path = tmp_path / "pol.json"
    save_policy(path, doc)
    text = json.loads(path.read_text())
    assert text["format"] == "prefc.policy/1"
    assert text["variables"] == list(c.mdp.variables)
    assert len(text["rows"]) == int((rows >= 0).sum())
    first = text["rows"][0]
    assert set(first) == {"state", "pdfa_state", "action"} and first["action"] in c.mdp.action_names
    loaded = load_policy(path, product, c.mdp)
    assert np.array_equal(loaded.probs, Policy.from_rows(product, rows).probs)
    sim = simulate(c.mdp, c.pdfa, product, loaded, runs=2000, seed=5)
    assert sim.agrees(res.outcomes[0])


@pytest.mark.parametrize("mutate", [
    lambda d: d.update(format="other/1"),
    lambda d: d.update(variables=["nope"]),
    lambda d: d["rows"][0].update(action="fly"),
    lambda d: d["rows"][0].update(pdfa_state=99),
    lambda d: d["rows"][0]["state"].update({d["variables"][0]: 999}),
    lambda d: d["rows"].append(dict(d["rows"][0])),
])
def test_policy_file_errors(garden, tmp_path, mutate):
    c, product, _, res = garden
    doc = policy_document(product, c.mdp, Policy.from_rows(product, res.policies[0]))
    mutate(doc)
    path = tmp_path / "bad.json"
    save_policy(path, doc)
    with pytest.raises(PrefcError) as exc:
        load_policy(path, product, c.mdp)
    assert exc.value.diagnostics[0].code == "E0603"


def test_policy_file_not_json(garden, tmp_path):
    c, product, *_ = garden
    path = tmp_path / "x.json"
    path.write_text("{nope")
    with pytest.raises(PrefcError) as exc:
        load_policy(path, product, c.mdp)
    assert exc.value.diagnostics[0].code == "E0603"


def test_reports(garden):
    c, product, _objectives, res = garden
    doc = solve_document(res, MOMDP.build(product, c.pdfa, "weak"))
    assert doc["format"] == "prefc.solve/1" and doc["order"] == "weak"
    assert [o["mp"] for o in doc["objectives"]] == [[["p1"]], [["p1"], ["p2"]], [["p1"], ["p3"]]]
    pol = doc["policies"][0]
    assert len(pol["values"]) == 3 and set(pol["outcomes"]) == {"0", "1", "2", "3"}
    assert doc["nondominated"] is True
    json.dumps(doc)
    from rich.console import Console

    console = Console(record=True, width=160)
    console.print(solve_table(res, c.pdfa))
    text = console.export_text()
    assert "{p1, p2}" in text and "0.241" in text
