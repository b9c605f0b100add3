"""Weighted-sum solving of the MOMDP for many weight vectors at once (DESIGN.md §4, §6).

Weight vectors are the columns of one matrix. A terminal product state (s⊥, q) is worth the sum
of the weights of the objectives containing q's node. States are solved level by level over the
condensation of the state graph (strongly connected components, topologically ordered): a level
of single acyclic states takes one exact Bellman step (backward induction); a level holding
cycles is solved by policy iteration warm-started by value iteration, which ends with exact
values (a linear solve per policy) and a Bellman residual below the tolerance.

Ties: among actions optimal for w (within ``tol``) the first is taken, except for weight
vectors with a (near) zero entry, which are refined lexicographically: among the w-optimal
actions, those best for the strictly positive secondary weight u = (1, ..., 1)/k. Every returned
policy carries a certificate — a strictly positive weight vector for which it is optimal
(w itself, or w + ε·u with the ε found from the Q tables) — and all returned value vectors are
checked pairwise for nondominance.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from prefc.base import progress
from prefc.base.diagnostics import Diagnostic, PrefcError
from prefc.planning.backward import BLOCK, level_actions, level_values, row_block
from prefc.planning.evaluate import evaluate, pareto_filter, policy_rows
from prefc.planning.objectives import membership
from prefc.planning.plan import Level, Plan, improper_states, make_plan
from prefc.planning.product import ProductMDP
from prefc.planning.relations import positive_equivalents, relations
from prefc.planning.weights import check_weights, default_workers, pool

TOL = 1e-12  # relative to the weight sum: ties and residuals
CHUNK = 64  # weight columns per backward pass (small keeps V in cache)


@dataclass
class SolveResult:
    weights: np.ndarray  # (m, k) as given
    policy_index: np.ndarray  # (m,): row of ``policies`` used for each weight vector
    policies: np.ndarray  # (u, n_states) int32: product choice row; -1 terminal or unreachable
    values: np.ndarray  # (m, k): P(reach Zi) from the initial state
    outcomes: np.ndarray  # (m, n_nodes): P(ending in node j)
    optimum: np.ndarray  # (m,): the weighted optimum w·v found by the Bellman pass
    certificates: np.ndarray  # (m, k): strictly positive weights the policy is optimal for
    certified: np.ndarray  # (m,) bool: a strictly positive certificate was found
    nondominated: bool  # no returned value vector dominates another (and all certified)
    objectives: list[frozenset[int]] = field(default_factory=list)
    stats: dict = field(default_factory=dict)

    @property
    def n_policies(self) -> int:
        return int(self.policies.shape[0])


def _bad(code: str, message: str, help: str | None = None) -> PrefcError:
    return PrefcError([Diagnostic.error(code, message, help=help)])


# ---- Bellman passes ------------------------------------------------------------------------


def _take(q: np.ndarray, act: np.ndarray) -> np.ndarray:
    return np.take_along_axis(q, act[:, None, :], axis=1)[:, 0, :]


def _first_best(Q: np.ndarray, tol: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(first action within ``tol`` of the best, the best value) per state and column of Q
    (n, c, m): ``(Q >= Q.max(1) - tol).argmax(1)`` and ``Q.max(1)``, by passes over the c
    action slices (faster than reducing over the middle axis when Q is in cache)."""
    c = Q.shape[1]
    best = Q[:, 0, :].copy()
    for j in range(1, c):
        np.maximum(best, Q[:, j, :], out=best)
    act = np.zeros(best.shape, dtype=np.int16)
    if c > 1:
        floor = best - tol
        for j in range(c - 1, -1, -1):  # the last write is the first action that ties
            np.copyto(act, j, where=Q[:, j, :] >= floor)
    return act, best


# LOWEST_BIT[x]: the index of the lowest set bit of the byte x (0 for x = 0)
LOWEST_BIT = np.array([(x & -x).bit_length() - 1 if x else 0 for x in range(256)],
                      dtype=np.int8)


def first_true(mask: np.ndarray) -> np.ndarray:
    """``mask.argmax(axis=1)`` for an (n, c, m) bool array, without numpy's transposing copy:
    up to eight choices are packed into one byte and its lowest set bit looked up."""
    c = mask.shape[1]
    if c > 8:
        return mask.argmax(axis=1)
    bits = mask.view(np.uint8)
    packed = bits[:, c - 1, :] << (c - 1)
    for a in range(c - 2, -1, -1):
        packed |= bits[:, a, :] << a
    return LOWEST_BIT[packed]


def _group_step(Qp, Qs, tol, allowed=None):
    """Best actions of one group. Qp, Qs: (n, c, m) primary / secondary Q (Qs may be None)."""
    if Qs is None and allowed is None and Qp.shape[1] < 2**15:
        act, bp = _first_best(Qp, tol)
        return act, bp, None, None
    if allowed is not None:
        Qp = np.where(allowed, Qp, -np.inf)
    bp = Qp.max(axis=1)
    tie = Qp >= (bp - tol)[:, None, :]
    if Qs is None:
        return first_true(tie), bp, None, None
    Qm = np.where(tie, Qs, -np.inf)
    bs = Qm.max(axis=1)
    act = first_true(Qm >= (bs - tol)[:, None, :])
    n, c, m = Qp.shape
    flat = (np.arange(n)[:, None] * c + act) * m + np.arange(m)  # (n, m) into Q.ravel()
    vp, vs = np.take(Qp, flat), np.take(Qs, flat)
    ds = Qs - vs[:, None, :]
    ratio = np.full(Qp.shape, np.inf)
    np.divide(vp[:, None, :] - Qp, ds, out=ratio, where=(ds > tol) & ~tie)
    eps = ratio.min(axis=(0, 1)) if ratio.size else np.full(m, np.inf)
    return act, vp, vs, eps


def _level_step(level: Level, Vp, Vs, act_out, tol, eps):
    """One exact Bellman step over an acyclic level. Where many of its transition rows repeat
    (:attr:`Level.distinct`), each distinct row's Q values are computed once for the whole
    level; otherwise a block of states at a time, so that a block's Q table (about BLOCK
    entries) stays in cache between the product and the maximum."""
    m = Vp.shape[1]
    if level.distinct[1] is not None:
        Qp_all = level.q_values(Vp)
        Qs_all = level.q_values(Vs) if Vs is not None else None
        for gr in level.groups:
            n = gr.hi - gr.lo
            rows = slice(gr.row_lo, gr.row_lo + gr.c * n)
            Qs = Qs_all[rows].reshape(n, gr.c, -1) if Qs_all is not None else None
            step = _group_step(Qp_all[rows].reshape(n, gr.c, m), Qs, tol)
            _keep(level.states[gr.lo:gr.hi], step, Vp, Vs, act_out, eps)
        return
    for gr in level.groups:
        n = gr.hi - gr.lo
        block = max(1, BLOCK // (gr.c * m))
        for lo in range(0, n, block):
            hi = min(n, lo + block)
            T = row_block(level.T, gr.row_lo + gr.c * lo, gr.row_lo + gr.c * hi)
            Qs = (T @ Vs).reshape(hi - lo, gr.c, -1) if Vs is not None else None
            step = _group_step((T @ Vp).reshape(hi - lo, gr.c, m), Qs, tol)
            _keep(level.states[gr.lo + lo:gr.lo + hi], step, Vp, Vs, act_out, eps)


def _keep(states: np.ndarray, step, Vp, Vs, act_out, eps) -> None:
    """Store one group step's actions and values (and the certificate ε) for ``states``."""
    act, vp, vs, e = step
    Vp[states] = vp
    if Vs is not None:
        Vs[states] = vs
        np.minimum(eps, e, out=eps)
    act_out[states] = act


def _q_groups(level: Level, V: np.ndarray):
    Q = level.q_values(V)
    m = V.shape[1]
    for gr in level.groups:
        n = gr.hi - gr.lo
        yield gr, Q[gr.row_lo:gr.row_lo + gr.c * n].reshape(n, gr.c, m)


def _evaluate_block(level: Level, V: np.ndarray, act: np.ndarray) -> None:
    """Exact values of the level's states under local actions ``act`` (n_b × m), in place."""
    states = level.states
    base = np.zeros(states.size, dtype=np.int64)
    for gr in level.groups:
        base[gr.lo:gr.hi] = gr.row_lo + gr.c * np.arange(gr.hi - gr.lo)
    chosen = base[:, None] + act  # (n_b, m) rows of level.T
    Vz = V.copy()
    Vz[states] = 0.0
    keys, inv = np.unique(chosen.T, axis=0, return_inverse=True)
    inv = inv.reshape(-1)
    for u in range(keys.shape[0]):
        cols = np.flatnonzero(inv == u)
        sub = level.T[keys[u]]
        A = sub[:, states]
        b = sub @ Vz[:, cols]
        M = (sp.identity(states.size, format="csc") - A).tocsc()
        sol = spla.splu(M).solve(np.ascontiguousarray(b))
        V[np.ix_(states, cols)] = sol.reshape(states.size, cols.size)


def _solve_cyclic_level(level: Level, V: np.ndarray, act_out: np.ndarray, tol: np.ndarray,
                        allowed: list[np.ndarray] | None = None, sweeps: int = 200) -> None:
    """Policy iteration over one level that holds cycles; values outside it are final."""
    states = level.states
    m = V.shape[1]
    act = np.zeros((states.size, m), dtype=np.int64)
    # value iteration warm start (from the current values, which are 0 or a lower bound)
    for _ in range(sweeps):
        delta = 0.0
        for k, (gr, Q) in enumerate(_q_groups(level, V)):
            if allowed is not None:
                Q = np.where(allowed[k], Q, -np.inf)
            new = Q.max(axis=1)
            st = states[gr.lo:gr.hi]
            delta = max(delta, float(np.max(np.abs(new - V[st]), initial=0.0)))
            V[st] = new
        if delta <= float(tol.min()):
            break
    for k, (gr, Q) in enumerate(_q_groups(level, V)):
        if allowed is not None:
            Q = np.where(allowed[k], Q, -np.inf)
        act[gr.lo:gr.hi] = ((Q.max(axis=1) - tol)[:, None, :] <= Q).argmax(axis=1)
    for _ in range(10_000):
        _evaluate_block(level, V, act)
        changed = False
        for k, (gr, Q) in enumerate(_q_groups(level, V)):
            if allowed is not None:
                Q = np.where(allowed[k], Q, -np.inf)
            cur = _take(Q, act[gr.lo:gr.hi])
            best = Q.max(axis=1)
            better = best > cur + tol
            if better.any():
                first = ((best - tol)[:, None, :] <= Q).argmax(axis=1)
                a = act[gr.lo:gr.hi]
                a[better] = first[better]
                changed = True
        if not changed:
            break
    act_out[states] = act


def _solve_cyclic_lex(level, Vp, Vs, act_out, tol, eps) -> None:
    """Lexicographic refinement on a cyclic level: optimise Vp, then Vs among its ties."""
    tmp = np.zeros_like(act_out)
    _solve_cyclic_level(level, Vp, tmp, tol)
    allowed = []
    for _gr, Q in _q_groups(level, Vp):
        allowed.append((Q.max(axis=1) - tol)[:, None, :] <= Q)
    _solve_cyclic_level(level, Vs, act_out, tol, allowed)
    # certificate: gaps of non-optimal actions against secondary gains
    act = act_out[level.states]
    Qs_groups = list(_q_groups(level, Vs))
    for k, (gr, Qp) in enumerate(_q_groups(level, Vp)):
        a = act[gr.lo:gr.hi]
        vp = _take(Qp, a)
        Qs = Qs_groups[k][1]
        vs = _take(Qs, a)
        Vp[level.states[gr.lo:gr.hi]] = vp
        ds = Qs - vs[:, None, :]
        with np.errstate(divide="ignore", invalid="ignore"):
            r = np.where((~allowed[k]) & (ds > tol), (vp[:, None, :] - Qp) / ds, np.inf)
        np.minimum(eps, r.min(axis=(0, 1)), out=eps)


def bellman(product: ProductMDP, plan: Plan, term_values: np.ndarray,
            secondary: np.ndarray | None, tol: np.ndarray):
    """One backward pass. term_values: (n_terminal, m) primary rewards, secondary likewise.

    Returns local actions (n_states × m, -1 at terminals), primary values (n_states × m) and
    the certificate ε per column (inf when no secondary is given or nothing restricts it).
    """
    n, m = product.n_states, term_values.shape[1]
    Vp = np.zeros((n, m))
    Vp[product.terminal_states] = term_values
    Vs = None
    if secondary is not None:
        Vs = np.zeros((n, m))
        Vs[product.terminal_states] = secondary
    act = np.full((n, m), -1, dtype=act_dtype(plan))
    eps = np.full(m, np.inf)
    for level in plan.levels:
        if not level.cyclic:
            _level_step(level, Vp, Vs, act, tol, eps)
        elif Vs is None:
            _solve_cyclic_level(level, Vp, act, tol)
        else:
            _solve_cyclic_lex(level, Vp, Vs, act, tol, eps)
    return act, Vp, eps


def max_choices(plan: Plan) -> int:
    return max((g.c for lv in plan.levels for g in lv.groups), default=1)


def act_dtype(plan: Plan) -> type[np.signedinteger]:
    """The smallest signed integer type holding every local action and -1."""
    c = max_choices(plan)
    return np.int8 if c <= 2**7 else np.int16 if c <= 2**15 else np.int64


# ---- the entry point -----------------------------------------------------------------------


def _check_proper(product: ProductMDP, plan: Plan) -> None:
    if not plan.acyclic:
        bad = improper_states(product)
        if bad.size:
            raise _bad("E0507", f"{bad.size} product states lie in an end component that "
                                f"never terminates (first: product state {int(bad[0])}, "
                                f"MDP state {int(product.mdp_state[bad[0]])})")


def refine_mask(W: np.ndarray, refine: str = "auto") -> np.ndarray:
    """The weight rows solved with lexicographic refinement ("auto": a (near) zero entry)."""
    m = W.shape[0]
    return {"auto": W.min(axis=1) < 1e-3 * W.sum(axis=1), "all": np.ones(m, bool),
            "none": np.zeros(m, bool)}[refine]


def _passes(product: ProductMDP, plan: Plan, R: np.ndarray, W: np.ndarray,
            cols_all: np.ndarray, refined: bool, chunk: int, done_before: int = 0,
            workers: int | None = None, out: np.ndarray | None = None):
    """Bellman passes over the weight rows ``cols_all`` of W, ``chunk`` at a time on
    ``workers`` threads (the chunks are independent; the result does not depend on their
    number): local actions (n_states × len(cols_all), written into ``out`` when given),
    optimum and certificate ε per column."""
    k = W.shape[1]
    optimum, eps = np.zeros(cols_all.size), np.full(cols_all.size, np.inf)
    if out is None:
        out = np.empty((product.n_states, cols_all.size), dtype=act_dtype(plan))
    wsum = W.sum(axis=1)
    starts = list(range(0, cols_all.size, chunk))

    def backward(start: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        cols = cols_all[start:start + chunk]
        tol = TOL * np.maximum(wsum[cols], 1e-300)
        sec = R @ np.full((k, cols.size), 1.0 / k) if refined else None
        act, Vp, e = bellman(product, plan, R @ W[cols].T, sec, tol)
        return act, Vp[product.initial].copy(), e

    with pool(workers, len(starts)) as run:
        for start, (act, opt, e) in zip(starts, run(backward, starts), strict=True):
            progress.report("weighted sums", done=done_before + start, of=W.shape[0])
            optimum[start:start + opt.size] = opt
            eps[start:start + opt.size] = e
            out[:, start:start + opt.size] = act
    return out, optimum, eps


def _passes_value_first(product: ProductMDP, plan: Plan, R: np.ndarray, W: np.ndarray,
                        cols_all: np.ndarray, beats: Callable[[np.ndarray, np.ndarray],
                                                              np.ndarray],
                        chunk: int, workers: int | None = None):
    """Unrefined passes over an acyclic plan (:mod:`prefc.planning.backward`): the values of
    a chunk first, then actions only for its columns that ``beats(cols, optimum)`` marks.
    (Local actions of the marked columns, in order; optimum of every column; the mark.)"""
    wsum = W.sum(axis=1)
    starts = list(range(0, cols_all.size, chunk))
    dtype = act_dtype(plan)

    def backward(start: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        cols = cols_all[start:start + chunk]
        V = np.zeros((product.n_states, cols.size))
        V[product.terminal_states] = R @ W[cols].T
        for level in plan.levels:
            level_values(level, V)
        opt = V[product.initial].copy()
        mark = beats(cols, opt)
        Vm = np.compress(mark, V, axis=1)  # (boolean column indexing is far slower)
        act = np.full(Vm.shape, -1, dtype=dtype)
        if act.size:
            tol = TOL * np.maximum(wsum[cols[mark]], 1e-300)
            for level in plan.levels:
                level_actions(level, Vm, tol, act)
        return act, opt, mark

    acts, optimum, marks = [], np.zeros(cols_all.size), np.zeros(cols_all.size, dtype=bool)
    with pool(workers, len(starts)) as run:
        for start, (act, opt, mark) in zip(starts, run(backward, starts), strict=True):
            progress.report("weighted sums", done=start, of=cols_all.size)
            optimum[start:start + opt.size] = opt
            marks[start:start + opt.size] = mark
            acts.append(act)
    act_all = (np.concatenate(acts, axis=1) if acts
               else np.full((product.n_states, 0), -1, dtype=dtype))
    return act_all, optimum, marks


def optima(product: ProductMDP, plan: Plan, R: np.ndarray, W: np.ndarray,
           chunk: int = CHUNK) -> np.ndarray:
    """The weighted-sum optimum from the initial state for each weight row of W — values
    only: no policy, no refinement (a refined policy has the same primary optimum)."""
    out = np.zeros(W.shape[0])
    wsum = W.sum(axis=1)
    for start in range(0, W.shape[0], chunk):
        Wc = W[start:start + chunk]
        V = np.zeros((product.n_states, Wc.shape[0]))
        V[product.terminal_states] = R @ Wc.T
        tol = TOL * np.maximum(wsum[start:start + chunk], 1e-300)
        for level in plan.levels:
            if level.cyclic:
                _solve_cyclic_level(level, V, np.zeros(V.shape, dtype=np.int64), tol)
                continue
            level_values(level, V)
        out[start:start + Wc.shape[0]] = V[product.initial]
    return out


def solve(product: ProductMDP, objectives: list[frozenset[int]], weights: np.ndarray, *,
          refine: str = "auto", plan: Plan | None = None, check_proper: bool = True,
          chunk: int = CHUNK, workers: int | None = None) -> SolveResult:
    """Optimal deterministic memoryless policies of the weighted sums, evaluated and checked.

    ``refine``: "auto" refines columns whose smallest weight is below 1e-3 of their sum,
    "all" refines every column, "none" none. Chunks of ``chunk`` weight columns are solved
    by ``workers`` threads (default: the usable cores, at most 4; SciPy's sparse products and
    NumPy's loops release the GIL); the result does not depend on their number.
    """
    t0 = time.perf_counter()
    k = len(objectives)
    if k == 0:
        raise _bad("E0601", "there are no objectives to weigh (a single preference node?)")
    W = check_weights(weights, k)
    if plan is None:
        plan = make_plan(product)
    if check_proper:
        _check_proper(product, plan)
    stats: dict = {"plan_s": time.perf_counter() - t0}
    R = membership(objectives, product.n_nodes)[product.terminal_node]  # (n_terminal, k)
    need = refine_mask(W, refine)
    ta = time.perf_counter()
    plain, lex = np.flatnonzero(~need), np.flatnonzero(need)
    act_all = np.empty((product.n_states, W.shape[0]), dtype=act_dtype(plan))  # plain, lex
    _, opt_p, eps_p = _passes(product, plan, R, W, plain, False, chunk, workers=workers,
                              out=act_all[:, :plain.size])
    _, opt_l, eps_l = _passes(product, plan, R, W, lex, True, chunk, plain.size, workers,
                              out=act_all[:, plain.size:])
    order = np.concatenate([plain, lex])
    optimum, eps = np.empty(W.shape[0]), np.empty(W.shape[0])
    optimum[order] = np.concatenate([opt_p, opt_l])
    eps[order] = np.concatenate([eps_p, eps_l])
    stats["solve_s"] = time.perf_counter() - ta
    return _assemble(product, plan, objectives, W, need, act_all, order, optimum, eps, stats,
                     t0, workers)


@dataclass
class Sweep:
    """The weighted-sum optimum of every weight row, and the policies of the improving rows
    (those whose optimum exceeds the given offset by more than the threshold)."""

    optimum: np.ndarray  # (m,) the weighted optimum w·v of every row
    improving: np.ndarray  # (m,) bool
    weights: np.ndarray  # (u, k) the improving rows, in order
    actions: np.ndarray  # (p, n_states) distinct local actions, -1 terminal or unreached
    policy_index: np.ndarray  # (u,) row of ``actions`` per improving row
    values: np.ndarray  # (u, k)
    outcomes: np.ndarray  # (u, n_nodes)
    certificates: np.ndarray  # (u, k) strictly positive weights the policy is optimal for
    certified: np.ndarray  # (u,) bool


def sweep(product: ProductMDP, objectives: list[frozenset[int]], weights: np.ndarray,
          offsets: np.ndarray, threshold: float, *, plan: Plan, check_proper: bool = True,
          chunk: int = CHUNK) -> Sweep:
    """Like :func:`solve`, but policies are made and evaluated only for the rows whose
    optimum exceeds ``offsets`` by more than ``threshold``. A row with a (near) zero entry
    that an affine relation between the objectives makes equivalent to a strictly positive
    one (:mod:`prefc.planning.relations`) is solved as that one; the other rows with a zero
    entry take a values-only pass, and the refined pass only where they improve. The other
    rows get the policies solve would give them."""
    W = check_weights(weights, len(objectives))
    if check_proper:
        _check_proper(product, plan)
    memb = membership(objectives, product.n_nodes)
    R = memb[product.terminal_node]
    need = refine_mask(W)
    Ws, shift = W.copy(), np.zeros(W.shape[0])  # the weights solved, w_s·v = w·v + shift
    H, c = relations(memb)
    if H.size and need.any():
        sub = np.flatnonzero(need)
        Wp, sh, usable = positive_equivalents(W[sub], H, c)
        Ws[sub[usable]], shift[sub[usable]] = Wp[usable], sh[usable]
        need[sub[usable]] = False
    optimum = np.empty(W.shape[0])
    plain, lex = np.flatnonzero(~need), np.flatnonzero(need)
    if plan.acyclic:  # actions only for the improving rows
        def beats(cols: np.ndarray, opt: np.ndarray) -> np.ndarray:
            return (opt - shift[cols]) - offsets[cols] > threshold

        act_p, opt_p, _ = _passes_value_first(product, plan, R, Ws, plain, beats, chunk)
    else:
        act_p, opt_p, eps_p = _passes(product, plan, R, Ws, plain, False, chunk)
    optimum[plain] = opt_p - shift[plain]
    optimum[lex] = optima(product, plan, R, W[lex], chunk)
    improving = optimum - offsets > threshold
    imp_p = np.flatnonzero(improving[plain])
    if plan.acyclic:  # the marked columns are the improving plain rows
        eps_p = np.full(plain.size, np.inf)  # unrefined: no certificate step
    else:
        act_p = act_p[:, imp_p]
    lex_imp = lex[improving[lex]]
    act_l, _, eps_l = _passes(product, plan, R, W, lex_imp, True, chunk)
    # the improving rows, numbered 0..u-1 in their order in W
    rows = np.flatnonzero(improving)
    local = np.full(W.shape[0], -1, dtype=np.int64)
    local[rows] = np.arange(rows.size)
    order = np.concatenate([local[plain[imp_p]], local[lex_imp]])
    eps = np.empty(rows.size)
    eps[order] = np.concatenate([eps_p[imp_p], eps_l])
    acts = np.concatenate([act_p, act_l], axis=1)
    del act_p
    canon, tdist, policy_index = _distinct_policies(product, plan, acts, order, rows.size)
    outcomes, values = _node_outcomes(product, memb, tdist)
    cert, certified = _certificates(Ws[rows], need[rows], eps)
    return Sweep(optimum, improving, W[rows], canon, policy_index, values[policy_index],
                 outcomes[policy_index], cert, certified)


def _distinct_policies(product: ProductMDP, plan: Plan, act_all: np.ndarray,
                       order: np.ndarray, m: int, workers: int | None = None):
    """Evaluate the passes' policies (column j of ``act_all`` solved row ``order[j]``):
    (distinct canonical local actions in order of first use, their terminal distributions
    (n_terminal × p), policy index of each of the m rows)."""
    canon, tdist, group_solved = evaluate(
        product, plan, act_all, workers=default_workers() if workers is None else workers)
    group_of = np.empty(m, dtype=np.int64)
    group_of[order] = group_solved
    first_use = np.full(canon.shape[0], m, dtype=np.int64)
    np.minimum.at(first_use, group_of, np.arange(m))
    rank = np.argsort(first_use, kind="stable")
    renum = np.empty_like(rank)
    renum[rank] = np.arange(rank.size)
    return canon[rank], tdist[:, rank], renum[group_of]


def _node_outcomes(product: ProductMDP, memb: np.ndarray, tdist: np.ndarray):
    """(P(ending in node j) (p × n_nodes), values (p × k)) from terminal distributions."""
    node_out = np.zeros((product.n_nodes, tdist.shape[1]))
    np.add.at(node_out, product.terminal_node, tdist)
    return node_out.T, node_out.T @ memb


def _certificates(W: np.ndarray, need: np.ndarray, eps: np.ndarray):
    """w itself when strictly positive; w + ε·u (ε from the Q tables) for refined rows."""
    u_sec = np.full(W.shape[1], 1.0 / W.shape[1])
    step = np.where(np.isfinite(eps), 0.5 * np.minimum(eps, 1.0), 1.0)
    cert = np.where(need[:, None], W + step[:, None] * u_sec, W)
    return cert, np.where(need, eps > 0, W.min(axis=1) > 0)


def _assemble(product: ProductMDP, plan: Plan, objectives: list[frozenset[int]],
             W: np.ndarray, need: np.ndarray, act_all: np.ndarray, order: np.ndarray,
             optimum: np.ndarray, eps: np.ndarray, stats: dict, t0: float,
             workers: int | None = None) -> SolveResult:
    """Evaluate the Bellman passes' policies (column j of ``act_all`` solved weight row
    ``order[j]`` of W) and check them: the :class:`SolveResult`."""
    k, m = W.shape[1], W.shape[0]
    memb = membership(objectives, product.n_nodes)  # (n_nodes, k)
    wsum = W.sum(axis=1)
    tb = time.perf_counter()
    canon, tdist, policy_index = _distinct_policies(product, plan, act_all, order, m, workers)
    policies = policy_rows(product, canon, np.arange(canon.shape[0]))
    t_eval = time.perf_counter() - tb
    outcomes_u, values_u = _node_outcomes(product, memb, tdist)
    outcomes = outcomes_u[policy_index]
    values = values_u[policy_index]
    cert, certified = _certificates(W, need, eps)
    pareto = pareto_filter(values_u) if values_u.size else np.ones(0, bool)
    mass_err = float(np.max(np.abs(outcomes_u.sum(axis=1) - 1.0), initial=0.0))
    opt_err = float(np.max(np.abs((W * values).sum(axis=1) - optimum), initial=0.0))
    nondominated = bool(pareto.all() and certified.all() and mass_err < 1e-9
                        and opt_err < 1e-9 * max(1.0, float(wsum.max())))
    stats.update({
        "states": product.n_states, "choices": product.n_choices,
        "transitions": product.n_transitions, "levels": len(plan.levels),
        "acyclic": plan.acyclic, "weights": m, "objectives": k,
        "refined": int(need.sum()),
        "policies": int(policies.shape[0]), "evaluate_s": t_eval,
        "total_s": time.perf_counter() - t0, "max_mass_error": mass_err,
        "max_optimum_error": opt_err, "dominated_policies": int((~pareto).sum()),
    })
    return SolveResult(W, policy_index, policies, values, outcomes, optimum, cert, certified,
                       nondominated, list(objectives), stats)
