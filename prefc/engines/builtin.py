"""prefc's own engine: exact Bellman steps, policy iteration on cycles, the exact front and
the occupancy LP (all of :mod:`prefc.planning`)."""

from __future__ import annotations

import numpy as np

from prefc.base import progress
from prefc.base.choices import DEFAULT_MAX_VERTICES, Ordering
from prefc.engines.base import Capabilities, Engine, Query
from prefc.planning.front import Front, pareto_front
from prefc.planning.lp import Constraint, QueryResult, maximize
from prefc.planning.momdp import MOMDP
from prefc.planning.weighted import SolveResult, solve


class BuiltinEngine(Engine):
    name = "builtin"
    description = "prefc's own sparse solver (exact Bellman steps, policy iteration on cycles)"
    capabilities = Capabilities(tuple(Ordering), tuple(Query), exact_values=True)

    def weighted(self, momdp: MOMDP, weights: np.ndarray) -> SolveResult:
        return solve(momdp.product, momdp.objective_list, weights)

    def pmax(self, momdp: MOMDP) -> np.ndarray:
        return solve(momdp.product, momdp.objective_list, np.eye(momdp.k)).optimum

    def front(self, momdp: MOMDP, epsilon: float | None = None,
              max_vertices: int = DEFAULT_MAX_VERTICES) -> Front:
        def tick(round_: dict) -> None:
            progress.report("Pareto front", vertices=round_["points"],
                            open_facets=round_["unsolved"], facets=round_["facets"],
                            gap=f"{round_['gap']:.2g}")

        return pareto_front(momdp.product, momdp.objective_list, epsilon=epsilon,
                            max_vertices=max_vertices, progress=tick)

    def maximize(self, momdp: MOMDP, objective: int, constraints: list[Constraint]
                 ) -> QueryResult:
        return maximize(momdp.product, momdp.objective_list, objective, constraints)
