"""The public Python API: compile a spec, then ask for the most preferred policies.

    >>> import prefc
    >>> compiled = prefc.compile_file("examples/garden.pref")
    >>> report = prefc.solve(compiled, order="weak", weights=[[0.5, 0.3, 0.2]])
    >>> report.values[0], report.policy(0)

Every query returns a report whose ``to_json()`` is the document ``prefc ... --format json``
prints, and whose policies can be saved (``save_policy``) and read back (``load_policy``).
The CLI parses flags, calls these functions and renders their reports.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from prefc.base import files
from prefc.base.choices import DEFAULT_MAX_OBJECTIVES, DEFAULT_MAX_VERTICES, Ordering
from prefc.base.diagnostics import Diagnostic, PrefcError
from prefc.compiler import Compiled, Options, check_file, compile_file, compile_source
from prefc.engines.base import Query
from prefc.engines.registry import get_engine
from prefc.export import documents
from prefc.export.documents import policy_document
from prefc.lang.prism import is_prism_path, needs_preference
from prefc.planning.compare import Comparison, compare_policies
from prefc.planning.front import Front
from prefc.planning.lp import Constraint, QueryResult, parse_constraint, parse_objective
from prefc.planning.momdp import MOMDP
from prefc.planning.objectives import node_names
from prefc.planning.policy import Policy, load_policy, outcome_distribution
from prefc.planning.product import ProductMDP, build_product
from prefc.planning.simulate import SimulationResult
from prefc.planning.simulate import simulate as run_simulation
from prefc.planning.weighted import SolveResult
from prefc.planning.weights import check_weights, normalise, random_weights

__all__ = [
    "MOMDP",
    "ComparisonReport",
    "Compiled",
    "FrontReport",
    "Options",
    "Policy",
    "QueryReport",
    "SimulationReport",
    "SolveReport",
    "ValuesReport",
    "check_file",
    "compare",
    "compile_file",
    "compile_source",
    "front",
    "load_policy_file",
    "make_momdp",
    "maximize",
    "save_policy",
    "simulate",
    "solve",
    "values",
]

PolicyLike = Policy | str | Path


def product_of(compiled: Compiled) -> ProductMDP:
    """The product of the compiled MDP and PDFA, built once per compiled spec."""
    if compiled.mdp is None:
        raise PrefcError([Diagnostic.error(
            "E0514", f"{compiled.path} has no `mdp {{ }}` block; there is nothing to plan in",
            help="`prefc compile --emit pdfa` works without one")])
    product = compiled.derived.get("product")
    if product is None:
        product = compiled.derived["product"] = build_product(
            compiled.mdp, compiled.pdfa, max_states=compiled.options.max_product_states)
    return product


def make_momdp(compiled: Compiled, order: Ordering | str = Ordering.WEAK, *,
               max_objectives: int = DEFAULT_MAX_OBJECTIVES) -> MOMDP:
    """The multi-objective MDP of ``order`` over the compiled spec; E0516 for a bare PRISM
    file (it has no preference)."""
    if is_prism_path(compiled.path):
        anchor = compiled.model.anchor if compiled.model is not None else None
        raise PrefcError([needs_preference(compiled.path, anchor)])
    return MOMDP.build(product_of(compiled), compiled.pdfa, Ordering(order),
                       max_objectives=max_objectives)


def save_policy(path: str | Path, document: dict[str, Any]) -> None:
    """Write a policy document (``prefc.policy/1``)."""
    files.write_text(path, documents.dumps_policy(document))


def load_policy_file(compiled: Compiled, policy: PolicyLike) -> Policy:
    """A policy given as an object or as a path to a policy file."""
    if isinstance(policy, Policy):
        return policy
    assert compiled.mdp is not None
    return load_policy(policy, product_of(compiled), compiled.mdp)


@dataclass
class _Report:
    compiled: Compiled
    momdp: MOMDP

    def policy_document(self, policy: Policy, *, weights: Sequence[float] = (),
                        values: Sequence[float] = (), outcomes: Sequence[float] = ()
                        ) -> dict[str, Any]:
        assert self.compiled.mdp is not None
        return policy_document(
            self.momdp.product, self.compiled.mdp, policy, spec=self.compiled.name,
            order=str(self.momdp.ordering),
            objectives=[self.momdp.goal_names(i) for i in range(self.momdp.k)],
            weights=[float(w) for w in weights], values=[float(v) for v in values],
            outcomes={str(n): float(p) for n, p in enumerate(outcomes)})


@dataclass
class SolveReport(_Report):
    """Optimal deterministic policies of weighted sums (Pareto optimal, certified)."""

    result: SolveResult
    stats: dict[str, Any] = field(default_factory=dict)

    @property
    def values(self) -> np.ndarray:
        return self.result.values

    @property
    def outcomes(self) -> np.ndarray:
        return self.result.outcomes

    def policy(self, i: int = 0) -> Policy:
        """The policy of weight vector ``i``."""
        rows = self.result.policies[int(self.result.policy_index[i])]
        return Policy.from_rows(self.momdp.product, rows)

    def policy_json(self, i: int = 0) -> dict[str, Any]:
        r = self.result
        return self.policy_document(self.policy(i), weights=r.weights[i], values=r.values[i],
                                    outcomes=r.outcomes[i])

    def to_json(self) -> dict[str, Any]:
        return documents.solve_document(self.result, self.momdp, extra_stats=self.stats)


@dataclass
class FrontReport(_Report):
    """The Pareto front: its vertices are deterministic policies, its facets certify it."""

    front: Front
    epsilon: float | None = None
    diagnostics: list[Diagnostic] = field(default_factory=list)

    def policy(self, i: int) -> Policy:
        """The deterministic policy of vertex ``i``."""
        return Policy.from_rows(self.momdp.product, self.front.policy_rows(self.momdp.product, i))

    def policy_json(self, i: int) -> dict[str, Any]:
        f = self.front
        return self.policy_document(self.policy(i), weights=f.weights[i], values=f.values[i],
                                    outcomes=f.outcomes[i])

    def to_json(self) -> dict[str, Any]:
        return documents.front_document(self.front, self.momdp, self.epsilon)


@dataclass
class QueryReport(_Report):
    """A constrained optimum and the randomized policy that attains it."""

    result: QueryResult

    def policy(self) -> Policy:
        return self.result.policy

    def policy_json(self) -> dict[str, Any]:
        q = self.result
        return self.policy_document(q.policy, values=q.values, outcomes=q.outcomes)

    def to_json(self) -> dict[str, Any]:
        return documents.query_document(self.result, self.momdp)


@dataclass
class ValuesReport(_Report):
    """The optimal values without policies: Pmax per objective, weighted-sum optima."""

    engine: str  # the flags that chose the engine, e.g. "--backend storm --storm-engine dd"
    pmax: np.ndarray  # (k,)
    weights: np.ndarray  # (m, k)
    optimum: np.ndarray  # (m,)

    def to_json(self) -> dict[str, Any]:
        return documents.values_document(self.momdp, self.engine, self.pmax, self.weights,
                                         self.optimum)


@dataclass
class SimulationReport:
    result: SimulationResult
    exact: np.ndarray  # the exact outcome distribution of the simulated policy
    node_names: list[str]

    @property
    def agrees(self) -> bool:
        return self.result.agrees(self.exact)

    def to_json(self) -> dict[str, Any]:
        return documents.simulate_document(self.result, self.exact, self.node_names)


@dataclass
class ComparisonReport:
    result: Comparison
    momdp: MOMDP
    policies: list[str]

    @property
    def verdict(self) -> str:
        return self.result.verdict

    def to_json(self) -> dict[str, Any]:
        return documents.compare_document(self.result, self.momdp, self.policies)


def weight_matrix(weights: Sequence[Sequence[float]] | np.ndarray | int | None, k: int, *,
                  seed: int = 0) -> np.ndarray:
    """Weight vectors as rows: given ones (checked and normalised to sum 1), ``n`` drawn
    uniformly from the simplex (seeded), or the uniform vector."""
    if weights is None:
        return np.full((1, k), 1.0 / k)
    if isinstance(weights, int | np.integer):
        return random_weights(k, int(weights), seed)
    return normalise(check_weights(np.asarray(weights, dtype=float), k))


def solve(compiled: Compiled, order: Ordering | str = Ordering.WEAK,
          weights: Sequence[Sequence[float]] | np.ndarray | int | None = None, *,
          seed: int = 0, backend: str = "builtin", storm_engine: str | None = None,
          max_objectives: int = DEFAULT_MAX_OBJECTIVES) -> SolveReport:
    """Most preferred policies by weighted sums: one optimal policy per weight vector."""
    engine = get_engine(backend, storm_engine)
    engine.ensure(Query.WEIGHTED)
    momdp = make_momdp(compiled, order, max_objectives=max_objectives)
    engine.ensure(Query.WEIGHTED, momdp)
    result = engine.weighted(momdp, weight_matrix(weights, momdp.k, seed=seed))
    return SolveReport(compiled, momdp, result)


def front(compiled: Compiled, order: Ordering | str = Ordering.WEAK, *,
          epsilon: float | None = None, backend: str = "builtin",
          storm_engine: str | None = None, max_objectives: int = DEFAULT_MAX_OBJECTIVES,
          max_vertices: int = DEFAULT_MAX_VERTICES) -> FrontReport:
    """The whole Pareto front: exact (certified to 1e-9), or within ``epsilon``; a front
    stopped at ``max_vertices`` says so in ``diagnostics`` (W0601) and reports its gap."""
    engine = get_engine(backend, storm_engine)
    engine.ensure(Query.FRONT)
    momdp = make_momdp(compiled, order, max_objectives=max_objectives)
    engine.ensure(Query.FRONT, momdp)
    result = engine.front(momdp, epsilon, max_vertices)
    report = FrontReport(compiled, momdp, result, epsilon)
    if result.n_vertices >= max_vertices and not (result.exact or (epsilon is not None
                                                  and result.gap <= epsilon)):
        report.diagnostics.append(Diagnostic.warning(
            "W0601", f"the front stopped at {result.n_vertices:,} vertices (--max-vertices "
            f"{max_vertices:,}) within {result.gap:.3g} of the true front",
            help="raise --max-vertices N, or ask for --epsilon"))
    return report


def maximize(compiled: Compiled, objective: int | str,
             subject_to: Sequence[str | Constraint] = (), *,
             order: Ordering | str = Ordering.WEAK, backend: str = "builtin",
             storm_engine: str | None = None,
             max_objectives: int = DEFAULT_MAX_OBJECTIVES) -> QueryReport:
    """max P(reach Z_objective) subject to ``"Zj >= c"`` / ``"Zj <= c"`` constraints."""
    engine = get_engine(backend, storm_engine)
    engine.ensure(Query.LP)
    momdp = make_momdp(compiled, order, max_objectives=max_objectives)
    engine.ensure(Query.LP, momdp)
    index = objective if isinstance(objective, int) else parse_objective(objective, momdp.k)
    constraints = [c if isinstance(c, Constraint) else parse_constraint(c, momdp.k)
                   for c in subject_to]
    return QueryReport(compiled, momdp, engine.maximize(momdp, index, constraints))


def values(compiled: Compiled, order: Ordering | str = Ordering.WEAK,
           weights: Sequence[Sequence[float]] | np.ndarray | int | None = None, *,
           seed: int = 0, backend: str = "builtin", storm_engine: str | None = None,
           max_objectives: int = DEFAULT_MAX_OBJECTIVES) -> ValuesReport:
    """The optimal values alone, no policies: Pmax of each objective and the optimum
    max_policy w·v of each weight vector (none when ``weights`` is None). The one query
    Storm's symbolic engines answer (``backend="storm", storm_engine="dd"|"hybrid"``)."""
    engine = get_engine(backend, storm_engine)
    engine.ensure(Query.VALUES)
    momdp = make_momdp(compiled, order, max_objectives=max_objectives)
    engine.ensure(Query.VALUES, momdp)
    W = (np.zeros((0, momdp.k)) if weights is None
         else weight_matrix(weights, momdp.k, seed=seed))
    pmax, optimum = engine.values(momdp, W, compiled)
    return ValuesReport(compiled, momdp, engine.flag, pmax, W, optimum)


def simulate(compiled: Compiled, policy: PolicyLike, runs: int = 10_000, seed: int = 0
             ) -> SimulationReport:
    """Run the policy on the MDP itself (PDFA state as memory) and set the outcome
    frequencies beside the exact probabilities: an independent check of the solver."""
    product = product_of(compiled)
    pol = load_policy_file(compiled, policy)
    assert compiled.mdp is not None
    result = run_simulation(compiled.mdp, compiled.pdfa, product, pol, runs, seed)
    exact = outcome_distribution(product, pol)
    return SimulationReport(result, exact, node_names(compiled.pdfa))


def compare(compiled: Compiled, a: PolicyLike, b: PolicyLike,
            order: Ordering | str = Ordering.WEAK, tol: float = 1e-9) -> ComparisonReport:
    """Does one policy stochastically dominate the other under ``order`` (Definition 6)?"""
    momdp = make_momdp(compiled, order)
    pa, pb = load_policy_file(compiled, a), load_policy_file(compiled, b)
    result = compare_policies(momdp, pa, pb, tol)
    return ComparisonReport(result, momdp, [str(p) if not isinstance(p, Policy) else "<policy>"
                                            for p in (a, b)])
