"""End-to-end garden benchmark: parse → PDFA → MDP → product → 1,000 weights → verification.

Prints stage times for Case 1 and Case 2 (``-D slip=true``) and a ratio against a baseline
measured in the same run: plain per-weight value iteration (one weight vector at a time,
sparse mat-vec plus ``np.maximum.reduceat`` until the values stop changing), timed on a
sample of weights and scaled to the full count. Targets: Case 1 ≤ 5 s, Case 2 ≤ 10 s.

    python benchmarks/bench_garden.py [--weights 1000] [--runs 10000] [--baseline-sample 20]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from prefc.compiler import Options, compile_file  # noqa: E402
from prefc.planning.objectives import membership, objective_sets  # noqa: E402
from prefc.planning.plan import make_plan  # noqa: E402
from prefc.planning.policy import Policy  # noqa: E402
from prefc.planning.product import ProductMDP, build_product  # noqa: E402
from prefc.planning.simulate import simulate  # noqa: E402
from prefc.planning.weighted import solve  # noqa: E402
from prefc.planning.weights import random_weights  # noqa: E402

GARDEN = ROOT / "examples" / "garden.pref"
TARGET = {"false": 5.0, "true": 10.0}


def baseline_vi(product: ProductMDP, objectives, w: np.ndarray) -> float:
    """Plain value iteration for one weight vector; returns the initial state's value."""
    R = membership(objectives, product.n_nodes)[product.terminal_node] @ w
    V = np.zeros(product.n_states)
    V[product.terminal_states] = R
    nonterm = np.flatnonzero(np.diff(product.row_starts) > 0)
    starts = product.row_starts[nonterm]
    while True:
        Q = product.transitions @ V
        new = np.maximum.reduceat(Q, starts)
        if np.max(np.abs(new - V[nonterm]), initial=0.0) < 1e-13:
            return float(V[product.initial])
        V[nonterm] = new


def run_case(slip: str, n_weights: int, runs: int, sample: int, order: str) -> None:
    times: dict[str, float] = {}
    t0 = time.perf_counter()
    compiled = compile_file(GARDEN, Options(overrides={"slip": slip}))
    times.update(compiled.timings)
    t = time.perf_counter()
    product = build_product(compiled.mdp, compiled.pdfa)
    times["product"] = time.perf_counter() - t
    t = time.perf_counter()
    objectives = objective_sets(product.n_nodes, product.node_edges, order)
    plan = make_plan(product)
    times["plan"] = time.perf_counter() - t
    W = random_weights(len(objectives), n_weights, seed=0)
    t = time.perf_counter()
    res = solve(product, objectives, W, plan=plan)
    times["solve"] = res.stats["solve_s"]
    times["evaluate"] = res.stats["evaluate_s"]
    times["solve+evaluate"] = time.perf_counter() - t
    t = time.perf_counter()
    worst = 0.0
    picks = np.unique(res.policy_index)[:3]
    for j in picks:
        i = int(np.flatnonzero(res.policy_index == j)[0])
        pol = Policy.from_rows(product, res.policies[j])
        sim = simulate(compiled.mdp, compiled.pdfa, product, pol, runs=runs, seed=int(j))
        se = np.sqrt(np.maximum(res.outcomes[i] * (1 - res.outcomes[i]), 1e-12) / runs)
        worst = max(worst, float(np.max(np.abs(sim.frequencies - res.outcomes[i]) / se)))
    times["verify (simulation)"] = time.perf_counter() - t
    total = time.perf_counter() - t0

    t = time.perf_counter()
    base_vals = [baseline_vi(product, objectives, W[i]) for i in range(sample)]
    base = (time.perf_counter() - t) / sample * n_weights
    agree = np.allclose(base_vals, res.optimum[:sample], atol=1e-9)

    print(f"\n== garden, slip={slip}, order={order}: MDP {compiled.mdp.n_states:,} states / "
          f"{compiled.mdp.n_transitions:,} transitions; product {product.n_states:,} / "
          f"{product.n_transitions:,}")
    for name, sec in times.items():
        print(f"  {name:<22} {sec:8.3f} s")
    print(f"  {'total':<22} {total:8.3f} s   (target ≤ {TARGET[slip]:.0f} s: "
          f"{'met' if total <= TARGET[slip] else 'MISSED'})")
    print(f"  weights {n_weights}, distinct policies {res.n_policies}, refined "
          f"{res.stats['refined']}, nondominated {res.nondominated}, simulation worst "
          f"|z| = {worst:.2f} over {len(picks)} policies × {runs} runs")
    print(f"  baseline: per-weight value iteration ≈ {base:8.3f} s for {n_weights} weights "
          f"(measured on {sample}); solve+evaluate is {base / times['solve+evaluate']:.1f}× "
          f"faster; optima agree: {agree}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--weights", type=int, default=1000)
    ap.add_argument("--runs", type=int, default=10_000)
    ap.add_argument("--baseline-sample", type=int, default=20)
    ap.add_argument("--order", default="weak", choices=["weak", "strong", "weak*"])
    args = ap.parse_args()
    for slip in ("false", "true"):
        run_case(slip, args.weights, args.runs, args.baseline_sample, args.order)


if __name__ == "__main__":
    main()
