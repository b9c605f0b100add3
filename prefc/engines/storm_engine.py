"""Storm (through stormpy) as an engine, ``--backend storm --storm-engine sparse|dd|hybrid``.

``sparse`` (the default): the product is exported as DRN and loaded by Storm; Storm's
schedulers are evaluated exactly on the product, so every value prefc reports is checked, not
taken on trust. ``dd`` and ``hybrid``: Storm's symbolic engines on the PRISM export
(:mod:`prefc.engines.storm_symbolic`); they return values without schedulers, so they answer
the optimal values (Pmax per objective, weighted-sum optima) and refuse everything else."""

from __future__ import annotations

from collections.abc import Mapping
from typing import ClassVar

import numpy as np

from prefc.base.choices import Ordering
from prefc.compiler import Compiled
from prefc.engines import storm
from prefc.engines.base import Capabilities, Engine, Query
from prefc.engines.storm_symbolic import symbolic_values
from prefc.export.drn import product_to_drn_objectives
from prefc.planning.evaluate import pareto_filter
from prefc.planning.momdp import MOMDP
from prefc.planning.policy import Policy, outcome_distribution
from prefc.planning.weighted import SolveResult
from prefc.planning.weights import check_weights


class StormEngine(Engine):
    name = "storm"
    description = "Storm through stormpy, on the product exported as DRN"
    capabilities = Capabilities(tuple(Ordering), (Query.WEIGHTED, Query.PMAX, Query.VALUES))
    why_not: ClassVar[Mapping[Query, str]] = {
        Query.FRONT: "Storm's Pareto query approximates the front from below and returns no "
                     "policy per vertex, so it cannot give prefc's exact, certified front",
        Query.LP: "Storm's multi-objective queries do not return the randomized policy that "
                  "meets the constraints",
    }

    def __init__(self) -> None:
        self._cache: tuple[object, tuple, storm.StormModel] | None = None

    def unavailable(self) -> str | None:
        return None if storm.available() else "the storm engine needs stormpy, which is not " \
                                              "installed"

    def install_help(self) -> str | None:
        return storm.INSTALL_HELP

    def model(self, momdp: MOMDP) -> storm.StormModel:
        """Storm's model of the product with one label per objective (the last one is kept)."""
        key = tuple(tuple(sorted(o)) for o in momdp.objectives)
        if self._cache is not None and self._cache[0] is momdp.product and self._cache[1] == key:
            return self._cache[2]
        drn = product_to_drn_objectives(momdp.product, momdp.objective_list)
        sm = storm.load_drn(drn, momdp.k)
        self._cache = (momdp.product, key, sm)
        return sm

    def pmax(self, momdp: MOMDP) -> np.ndarray:
        return storm.pmax(self.model(momdp))

    def weighted(self, momdp: MOMDP, weights: np.ndarray) -> SolveResult:
        """Storm's optimal scheduler per weight vector, evaluated exactly on the product; its
        certificate is the weight vector itself (certified when strictly positive)."""
        product = momdp.product
        W = check_weights(weights, momdp.k)
        res = storm.weighted(self.model(momdp), W, scheduler=True)
        assert res.choices is not None
        rows = storm.drn_rows_to_product(product, res.choices)  # (m, n_states)
        policies, index = np.unique(rows, axis=0, return_inverse=True)
        index = index.reshape(-1)
        outcomes_u = np.stack([outcome_distribution(product, Policy.from_rows(product, r))
                               for r in policies])
        values_u = momdp.values(outcomes_u)
        values = values_u[index]
        certified = W.min(axis=1) > 0
        opt_err = float(np.max(np.abs((W * values).sum(axis=1) - res.optimum), initial=0.0))
        nondominated = bool(pareto_filter(values_u).all() and certified.all()
                            and opt_err < 1e-6)
        stats = {"backend": self.name, "states": product.n_states, "weights": W.shape[0],
                 "policies": int(policies.shape[0]), "max_optimum_error": opt_err}
        return SolveResult(W, index, policies.astype(np.int32), values, outcomes_u[index],
                           res.optimum, W.copy(), certified, nondominated,
                           momdp.objective_list, stats)


class StormSymbolicEngine(Engine):
    """Storm's ``dd`` or ``hybrid`` engine on the PRISM export: optimal values only."""

    name = "storm"
    capabilities = Capabilities(tuple(Ordering), (Query.PMAX, Query.VALUES))
    why_not: ClassVar[Mapping[Query, str]] = {
        Query.WEIGHTED: "Storm's symbolic engines return no scheduler, so there is no policy "
                        "per weight vector",
        Query.FRONT: "Storm's multi-objective queries need its sparse engine",
        Query.LP: "Storm's multi-objective queries need its sparse engine",
    }
    help_for: ClassVar[Mapping[Query, str]] = {
        Query.WEIGHTED: "ask for the optimal values alone with --values, or use "
                        "--storm-engine sparse",
    }

    def __init__(self, variant: str) -> None:
        self.variant = variant
        self.description = f"Storm's {variant} engine on the PRISM export (values only)"

    @property
    def flag(self) -> str:
        return f"--backend storm --storm-engine {self.variant}"

    def unavailable(self) -> str | None:
        return None if storm.available() else f"Storm's {self.variant} engine needs stormpy, " \
                                              "which is not installed"

    def install_help(self) -> str | None:
        return storm.INSTALL_HELP

    def values(self, momdp: MOMDP, weights: np.ndarray, compiled: Compiled
               ) -> tuple[np.ndarray, np.ndarray]:
        W = check_weights(weights, momdp.k) if len(weights) else np.zeros((0, momdp.k))
        res = symbolic_values(compiled, momdp.goals, W, self.variant)
        return res.pmax, res.optimum


class StormDdEngine(StormSymbolicEngine):
    def __init__(self) -> None:
        super().__init__("dd")


class StormHybridEngine(StormSymbolicEngine):
    def __init__(self) -> None:
        super().__init__("hybrid")
