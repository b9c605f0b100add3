"""Commands as lookup tables over the variables they read (DESIGN.md §3).

A deep model is explored in many small blocks, and evaluating a command's expressions costs
about the same on a block of ten states as on ten thousand. A command that reads few enough
variables (the product of their ranges at most :data:`TABLE_LIMIT`) is therefore evaluated
once on every valuation of those variables; a block then gathers its guard, and its
branches' probabilities and code changes, at each state's index into that product.

The table holds exactly what the expressions give (the same numpy operations, elementwise),
and marks the valuations where something would be reported (an evaluation error, a value
out of range, a bad probability): a block that meets one of them where it matters is
expanded from the expressions as before, which reports it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, is_dataclass

import numpy as np

from prefc.lang import ast
from prefc.spec.model import PROB_TOLERANCE, Command, SymbolicModel
from prefc.spec.values import CExpr, Env

TABLE_LIMIT = 1 << 15  # the most valuations a command's table covers
TABLE_AFTER = 3  # blocks that evaluate a command from its expressions before tabulating it


@dataclass
class CommandTable:
    """A command on every valuation of ``vars`` (``key`` = Σ (value − lo) · stride)."""

    vars: tuple[int, ...]
    names: tuple[str, ...]
    los: tuple[int, ...]
    strides: tuple[int, ...]
    guard: np.ndarray  # bool (S,)
    guard_bad: np.ndarray | None  # bool (S,): evaluating the guard fails here
    P: np.ndarray  # float64 (K, S)
    D: np.ndarray  # int64 (K, S): change of the state code
    E: np.ndarray  # bool (K, S): goes to s⊥
    bad: np.ndarray | None  # bool (S,): evaluating the branches would report something


def _names(node: object, out: set[str]) -> None:
    """The identifiers in an AST node (iteratively)."""
    stack = [node]
    while stack:
        x = stack.pop()
        if isinstance(x, ast.Name):
            out.add(x.id)
        elif isinstance(x, tuple | list):
            stack.extend(x)
        elif is_dataclass(x) and not isinstance(x, type):
            stack.extend(getattr(x, f.name) for f in fields(x))


def read_variables(model: SymbolicModel, cmd: Command) -> set[int]:
    """The variables ``cmd`` may read or write (formulas expanded)."""
    position = {v.name: i for i, v in enumerate(model.variables)}
    formulas = model.declarations.formulas
    names: set[str] = set()
    _names(cmd.node, names)
    seen: set[str] = set()
    todo = list(names)
    while todo:
        n = todo.pop()
        if n in seen:
            continue
        seen.add(n)
        if n in formulas and n not in position:
            more: set[str] = set()
            _names(formulas[n], more)
            todo.extend(more - seen)
    out = {position[n] for n in seen if n in position}
    for br in cmd.branches:
        out.update(up.var for up in br.updates)
    return out


def _eval(c: CExpr, env: Env, need: np.ndarray | None) -> tuple[np.ndarray, np.ndarray | None]:
    """``c`` on the table's states and where its evaluation fails (None: nowhere)."""
    if not c.risky:
        return c.full(env), None
    env.need, env.errs = need, []
    try:
        value = c.full(env)
    finally:
        env.need = None
    failed = None
    for _, _, _, bad in env.errs:
        failed = bad if failed is None else failed | bad
    env.errs = []
    return value, failed


def _or(a: np.ndarray | None, b: np.ndarray | None) -> np.ndarray | None:
    if a is None:
        return b
    return a if b is None else a | b


def _typed(cmd: Command) -> bool:
    return cmd.guard.type != "error" and not any(
        br.prob is not None and br.prob.type == "error" for br in cmd.branches)


def build_table(model: SymbolicModel, cmd: Command,
                var_ids: tuple[int, ...] | None = None) -> CommandTable | None:
    """``cmd``'s table (over ``var_ids``, by default the variables it reads), or None (too
    many valuations, or a name the table cannot see)."""
    if not _typed(cmd):
        return None
    if var_ids is None:
        var_ids = tuple(sorted(read_variables(model, cmd)))
    variables = [model.variables[i] for i in var_ids]
    size = math.prod(v.radix for v in variables)
    if size > TABLE_LIMIT:
        return None
    strides, s = [], 1
    for v in reversed(variables):
        strides.append(s)
        s *= v.radix
    strides.reverse()
    local = np.arange(size, dtype=np.int64)
    cols = {v.name: (local // st) % v.radix + v.lo for v, st in zip(variables, strides,
                                                                   strict=True)}
    env = Env(size, cols)
    try:
        return _tabulate(model, cmd, env, var_ids, tuple(strides))
    except KeyError:  # it reads a variable the AST walk did not find: no table
        return None


def _tabulate(model: SymbolicModel, cmd: Command, env: Env, var_ids: tuple[int, ...],
              strides: tuple[int, ...]) -> CommandTable:
    n = env.n
    guard, guard_bad = _eval(cmd.guard, env, None)
    guard = np.asarray(guard, dtype=bool)
    K = len(cmd.branches)
    P = np.empty((K, n))
    D = np.zeros((K, n), dtype=np.int64)
    E = np.zeros((K, n), dtype=bool)
    bad: np.ndarray | None = None
    for k, br in enumerate(cmd.branches):
        if br.prob is None:
            P[k] = 1.0
        else:
            p, failed = _eval(br.prob, env, None)
            p = p.astype(np.float64, copy=False)
            bad = _or(bad, failed)
            bad = _or(bad, ~np.isfinite(p) | (p < 0))
            P[k] = p if failed is None else np.where(failed, 0.0, p)
        if br.end:
            E[k] = True
            continue
        for up in br.updates:
            var = model.variables[up.var]
            used = P[k] > 0
            new, failed = _eval(up.value, env, used)
            new = new.astype(np.int64, copy=False)
            bad = _or(bad, failed)
            bad = _or(bad, ((new < var.lo) | (new > var.hi)) & used)
            D[k] += (new - env.cols[var.name]) * var.mult
    total = P.sum(axis=0)
    bad = _or(bad, np.abs(total - 1.0) > PROB_TOLERANCE)
    if bad is not None and not bad.any():
        bad = None
    if guard_bad is not None and not guard_bad.any():
        guard_bad = None
    names = tuple(model.variables[i].name for i in var_ids)
    los = tuple(model.variables[i].lo for i in var_ids)
    return CommandTable(var_ids, names, los, strides, guard, guard_bad, P, D, E, bad)


@dataclass
class StackTable:
    """The commands of one module for one action on every valuation of ``vars`` (the
    variables any of them reads): their guards side by side, their branches padded with
    zero-probability slots to the most any of them has."""

    vars: tuple[int, ...]
    names: tuple[str, ...]
    los: tuple[int, ...]
    strides: tuple[int, ...]
    guard: np.ndarray  # bool (C, S)
    guard_bad: np.ndarray | None  # bool (C, S)
    P: np.ndarray  # float64 (C·S, K): command c at valuation s is row c·S + s
    D: np.ndarray  # int64 (C·S, K)
    E: np.ndarray  # bool (C·S, K)
    bad: np.ndarray | None  # bool (C, S)
    const: bool  # every probability is a constant


def build_stack(model: SymbolicModel, cmds: list[Command]) -> StackTable | None:
    """The commands ``cmds``' stacked table, or None (see :func:`build_table`)."""
    if not all(_typed(c) for c in cmds):
        return None
    reads: set[int] = set()
    for c in cmds:
        reads |= read_variables(model, c)
    var_ids = tuple(sorted(reads))
    tables = [build_table(model, c, var_ids) for c in cmds]
    if any(t is None for t in tables):
        return None
    ts = [t for t in tables if t is not None]
    size = ts[0].guard.shape[0]
    K = max(t.P.shape[0] for t in ts)
    C = len(ts)
    P = np.zeros((C, size, K))
    D = np.zeros((C, size, K), dtype=np.int64)
    E = np.zeros((C, size, K), dtype=bool)
    for c, t in enumerate(ts):
        k = t.P.shape[0]
        P[c, :, :k], D[c, :, :k], E[c, :, :k] = t.P.T, t.D.T, t.E.T
    guard_bad = bad = None
    if any(t.guard_bad is not None for t in ts):
        guard_bad = np.array([np.zeros(size, bool) if t.guard_bad is None else t.guard_bad
                              for t in ts])
    if any(t.bad is not None for t in ts):
        bad = np.array([np.zeros(size, bool) if t.bad is None else t.bad for t in ts])
    const = all(br.prob is None or br.prob.is_const for c in cmds for br in c.branches)
    return StackTable(var_ids, ts[0].names, ts[0].los, ts[0].strides,
                      np.array([t.guard for t in ts]), guard_bad,
                      P.reshape(C * size, K), D.reshape(C * size, K), E.reshape(C * size, K),
                      bad, const)
