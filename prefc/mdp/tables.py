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
from collections.abc import Callable
from dataclasses import dataclass, fields, is_dataclass

import numpy as np

from prefc.lang import ast
from prefc.spec.model import PROB_TOLERANCE, Command, SymbolicModel, Update
from prefc.spec.values import CExpr, Env, failed_states

TABLE_LIMIT = 1 << 12  # the most valuations a table covers at first (about 0.6 ms) ...
TABLE_MAX = 1 << 19  # ... growing with the blocks that need it (tried again at 2^k) to this
TABLE_PER_USE = 256  # valuations worth tabulating per block met so far (a valuation costs
# about 150 ns to tabulate; a block evaluating a command from its expressions about 40 µs)
TABLE_AFTER = 3  # blocks that evaluate a command from its expressions before tabulating it


def table_limit(uses: int) -> int:
    """The most valuations worth tabulating for a command met in ``uses`` blocks (as many
    blocks are likely to follow)."""
    return min(TABLE_MAX, max(TABLE_LIMIT, TABLE_PER_USE * uses))


def retry(uses: int) -> bool:
    """Whether to try tabulating again (with a larger limit) at the ``uses``-th block."""
    return uses == TABLE_AFTER + 1 or (uses > TABLE_AFTER and uses & (uses - 1) == 0)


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
    # a command reading too many variables for one table: its updates' code changes, each
    # part over the variables its updates read (``D`` above is then zero)
    parts: tuple[UpdatePart, ...] = ()


@dataclass
class UpdatePart:
    """Some updates of a command on every valuation of the variables they read and write:
    their code change per branch (``D``) and where one of them fails or leaves its range
    (``bad``, whether the branch is taken or not)."""

    vars: tuple[int, ...]
    names: tuple[str, ...]
    los: tuple[int, ...]
    strides: tuple[int, ...]
    D: np.ndarray  # int64 (K, S)
    bad: np.ndarray | None  # bool (S,)


Reads = Callable[[SymbolicModel, Command], set[int]]


_FIELDS: dict[type, tuple[str, ...]] = {}  # an AST class -> the names of its fields


def _names(node: object, out: set[str]) -> None:
    """The identifiers in an AST node (iteratively)."""
    stack = [node]
    while stack:
        x = stack.pop()
        if isinstance(x, ast.Name):
            out.add(x.id)
        elif isinstance(x, tuple | list):
            stack.extend(x)
        else:
            names = _FIELDS.get(type(x))
            if names is None:  # the fields of the AST's node classes, but their spans
                is_node = is_dataclass(x) and type(x).__module__ == ast.__name__
                names = _FIELDS[type(x)] = tuple(
                    f.name for f in fields(x) if f.name != "span") if is_node else ()
            stack.extend(getattr(x, n) for n in names)


def node_variables(model: SymbolicModel, node: object) -> set[int]:
    """The variables an AST node names (formulas expanded)."""
    position = {v.name: i for i, v in enumerate(model.variables)}
    formulas = model.declarations.formulas
    names: set[str] = set()
    _names(node, names)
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
    return {position[n] for n in seen if n in position}


def read_variables(model: SymbolicModel, cmd: Command) -> set[int]:
    """The variables ``cmd`` may read or write (formulas expanded)."""
    out = node_variables(model, cmd.node)
    for br in cmd.branches:
        out.update(up.var for up in br.updates)
    return out


def _eval(c: CExpr, env: Env, need: np.ndarray | None) -> tuple[np.ndarray, np.ndarray | None]:
    """``c`` on the table's states and where its evaluation fails (None: nowhere)."""
    value, errs = env.evaluate(c, need)
    return value, failed_states(errs)


def _or(a: np.ndarray | None, b: np.ndarray | None) -> np.ndarray | None:
    if a is None:
        return b
    return a if b is None else a | b


def _typed(cmd: Command) -> bool:
    return cmd.guard.type != "error" and not any(
        br.prob is not None and br.prob.type == "error" for br in cmd.branches)


def build_table(model: SymbolicModel, cmd: Command, var_ids: tuple[int, ...] | None = None,
                limit: int = TABLE_LIMIT, reads: Reads | None = None) -> CommandTable | None:
    """``cmd``'s table (over ``var_ids``, by default the variables it reads), or None (too
    many valuations, or a name the table cannot see)."""
    if not _typed(cmd):
        return None
    if var_ids is None:
        var_ids = tuple(sorted((reads or read_variables)(model, cmd)))
    space = _valuations(model, var_ids, limit)
    if space is None:
        return None
    env, strides = space
    try:
        return _tabulate(model, cmd, env, var_ids, strides)
    except KeyError:  # it reads a variable the AST walk did not find: no table
        return None


def _valuations(model: SymbolicModel, var_ids: tuple[int, ...], limit: int
                ) -> tuple[Env, tuple[int, ...]] | None:
    """Every valuation of the variables ``var_ids`` as a block, and the strides; None when
    there are more than ``limit``."""
    variables = [model.variables[i] for i in var_ids]
    size = math.prod(v.radix for v in variables)
    if size > limit:
        return None
    strides, s = [], 1
    for v in reversed(variables):
        strides.append(s)
        s *= v.radix
    strides.reverse()
    local = np.arange(size, dtype=np.int64)
    cols = {v.name: (local // st) % v.radix + v.lo for v, st in zip(variables, strides,
                                                                   strict=True)}
    return Env(size, cols), tuple(strides)


def build_split(model: SymbolicModel, cmd: Command, limit: int) -> CommandTable | None:
    """``cmd``'s table with its updates apart (:class:`UpdatePart`), for a command whose
    variables together have more than ``limit`` valuations: its guard and probabilities
    over the variables they read, its updates grouped over at most ``limit`` valuations
    each; None if either does not fit (or a name the table cannot see)."""
    if not _typed(cmd):
        return None
    base, groups = _split_plan(model, cmd)
    groups = _merged(model, groups, limit)
    if groups is None or not groups:
        return None
    space = _valuations(model, tuple(sorted(base)), limit)
    if space is None:
        return None
    try:
        table = _tabulate(model, cmd, space[0], tuple(sorted(base)), space[1], updates=False)
        parts = tuple(_update_part(model, cmd, vs, ups, limit) for vs, ups in groups)
    except KeyError:
        return None
    table.parts = parts
    return table


# (id(model), id(command)) -> (model, command, plan): the variables of a command's parts,
# found once (a split is tried again at larger limits); the objects kept make the ids unique
_PLANS: dict[tuple[int, int], tuple[SymbolicModel, Command, tuple]] = {}
PLANS_KEPT = 4096


def _split_plan(model: SymbolicModel, cmd: Command) -> tuple:
    """The variables of ``cmd``'s guard and probabilities, and each update's with it."""
    got = _PLANS.get((id(model), id(cmd)))
    if got is not None and got[0] is model and got[1] is cmd:
        return got[2]
    base: set[int] = node_variables(model, cmd.node.guard)
    for br in cmd.branches:
        if br.node.prob is not None:
            base |= node_variables(model, br.node.prob)
    groups: list[tuple[set[int], list[tuple[int, object]]]] = []
    for k, br in enumerate(cmd.branches):
        for up in br.updates:
            groups.append((node_variables(model, up.node.value) | {up.var}, [(k, up)]))
    if len(_PLANS) >= PLANS_KEPT:
        _PLANS.clear()
    plan = _PLANS[(id(model), id(cmd))] = (model, cmd, (frozenset(base), groups))
    return plan[2]


def _merged(model: SymbolicModel, groups: list, limit: int) -> list | None:
    """The update groups joined greedily (largest first, each into the group it grows
    least, then the smallest) while a union has at most ``limit`` valuations; None if one
    group alone has more."""

    def size(vs: set[int]) -> int:
        return math.prod(model.variables[i].radix for i in vs)

    out: list[tuple[set[int], list]] = []
    for vs, ups in sorted(groups, key=lambda g: -size(g[0])):
        if size(vs) > limit:
            return None
        fits = [(size(vs | o[0]) // size(o[0]), size(vs | o[0]), i)
                for i, o in enumerate(out) if size(vs | o[0]) <= limit]
        if fits:
            i = min(fits)[2]
            out[i] = (out[i][0] | vs, out[i][1] + ups)
        else:
            out.append((set(vs), list(ups)))
    return out


def _code_change(model: SymbolicModel, up: Update, env: Env, used: np.ndarray | None
                 ) -> tuple[np.ndarray, np.ndarray | None]:
    """An update's change of the state code per valuation, and where it fails or leaves
    its variable's range (on ``used`` valuations only, if given)."""
    var = model.variables[up.var]
    new, failed = _eval(up.value, env, used)
    new = new.astype(np.int64, copy=False)
    out = (new < var.lo) | (new > var.hi)
    return (new - env.cols[var.name]) * var.mult, _or(failed, out if used is None else out & used)


def _update_part(model: SymbolicModel, cmd: Command, var_set: set[int], ups: list,
                 limit: int) -> UpdatePart:
    var_ids = tuple(sorted(var_set))
    space = _valuations(model, var_ids, limit)
    assert space is not None
    env, strides = space
    D = np.zeros((len(cmd.branches), env.n), dtype=np.int64)
    bad: np.ndarray | None = None
    for k, up in ups:
        change, failed = _code_change(model, up, env, None)
        bad = _or(bad, failed)
        D[k] += change
    if bad is not None and not bad.any():
        bad = None
    names = tuple(model.variables[i].name for i in var_ids)
    los = tuple(model.variables[i].lo for i in var_ids)
    return UpdatePart(var_ids, names, los, strides, D, bad)


@dataclass
class GuardTable:
    """A command's guard alone on every valuation of the variables it reads (the command
    as a whole reads too many): its branches are evaluated from their expressions."""

    vars: tuple[int, ...]
    names: tuple[str, ...]
    los: tuple[int, ...]
    strides: tuple[int, ...]
    guard: np.ndarray  # bool (S,)
    guard_bad: np.ndarray | None  # bool (S,)


def build_guard(model: SymbolicModel, cmd: Command, limit: int) -> GuardTable | None:
    """``cmd``'s guard table, or None (see :func:`build_table`)."""
    if cmd.guard.type == "error":
        return None
    var_ids = tuple(sorted(node_variables(model, cmd.node.guard)))
    space = _valuations(model, var_ids, limit)
    if space is None:
        return None
    env, strides = space
    variables = [model.variables[i] for i in var_ids]
    try:
        guard, bad = _eval(cmd.guard, env, None)
    except KeyError:
        return None
    if bad is not None and not bad.any():
        bad = None
    return GuardTable(var_ids, tuple(v.name for v in variables),
                      tuple(v.lo for v in variables), strides,
                      np.broadcast_to(np.asarray(guard, dtype=bool), (env.n,)), bad)


def _tabulate(model: SymbolicModel, cmd: Command, env: Env, var_ids: tuple[int, ...],
              strides: tuple[int, ...], updates: bool = True) -> CommandTable:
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
        for up in br.updates if updates else ():
            change, failed = _code_change(model, up, env, P[k] > 0)
            bad = _or(bad, failed)
            D[k] += change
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


@dataclass
class CommandList:
    """The commands of one module for one action, each with its own table (their variables
    together have too many valuations for a :class:`StackTable`)."""

    tables: list[CommandTable | GuardTable]
    const: bool  # every probability is a constant
    flat: FlatTables | None = None  # the tables end to end, once all are tabulated whole
    # (a split table's updates stay in its parts)


@dataclass
class FlatTables:
    """The whole tables of a :class:`CommandList` end to end (command ``c`` at valuation
    ``s`` is row ``offsets[c] + s``), branches padded with zero-probability slots: a block
    gathers every command's guard, or every pair's distribution, at once."""

    offsets: np.ndarray  # int64 (C,)
    guard: np.ndarray  # bool (R,)
    guard_bad: np.ndarray | None  # bool (R,)
    P: np.ndarray  # float64 (R, K)
    D: np.ndarray  # int64 (R, K)
    E: np.ndarray  # bool (R, K)
    bad: np.ndarray | None  # bool (R,)
    split: tuple[int, ...] = ()  # the commands with update parts (their D above is zero)


def flat_tables(lst: CommandList) -> FlatTables | None:
    """``lst``'s :class:`FlatTables` (built once), or None while a command has only its
    guard tabulated."""
    if lst.flat is not None:
        return lst.flat
    ts = [t for t in lst.tables if isinstance(t, CommandTable)]
    if len(ts) < len(lst.tables):
        return None
    sizes = [t.guard.shape[0] for t in ts]
    offsets = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)
    R, K = sum(sizes), max(t.P.shape[0] for t in ts)
    P, D, E = np.zeros((R, K)), np.zeros((R, K), np.int64), np.zeros((R, K), bool)
    for t, o, size in zip(ts, offsets.tolist(), sizes, strict=True):
        k = t.P.shape[0]
        P[o:o + size, :k], D[o:o + size, :k], E[o:o + size, :k] = t.P.T, t.D.T, t.E.T

    def joined(parts: list[np.ndarray | None]) -> np.ndarray | None:
        if all(x is None for x in parts):
            return None
        return np.concatenate([np.zeros(size, bool) if x is None else x
                               for x, size in zip(parts, sizes, strict=True)])

    lst.flat = FlatTables(offsets, np.concatenate([np.broadcast_to(t.guard, (size,))
                                                   for t, size in zip(ts, sizes, strict=True)]),
                          joined([t.guard_bad for t in ts]), P, D, E,
                          joined([t.bad for t in ts]),
                          tuple(c for c, t in enumerate(ts) if t.parts))
    return lst.flat


def _const(cmds: list[Command]) -> bool:
    return all(br.prob is None or br.prob.is_const for c in cmds for br in c.branches)


def build_stack(model: SymbolicModel, cmds: list[Command], limit: int = TABLE_LIMIT,
                joint: bool = True, reads: Reads | None = None
                ) -> StackTable | CommandList | None:
    """The commands ``cmds``' stacked table (if ``joint``), else a table each, else None
    (see :func:`build_table`)."""
    if not all(_typed(c) for c in cmds):
        return None
    read = reads or read_variables
    union: set[int] = set()
    for c in cmds:
        union |= read(model, c)
    var_ids = tuple(sorted(union))
    if not joint or len(cmds) * math.prod(model.variables[i].radix for i in var_ids) > limit:
        each: list[CommandTable | GuardTable | None] = []
        for c in cmds:
            t = build_table(model, c, None, limit, read) or build_split(model, c, limit)
            each.append(t if t is not None else build_guard(model, c, limit))
        if any(t is None for t in each) or all(isinstance(t, GuardTable) for t in each):
            return None
        return CommandList([t for t in each if t is not None], _const(cmds))
    tables = [build_table(model, c, var_ids, limit) for c in cmds]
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
    return StackTable(var_ids, ts[0].names, ts[0].los, ts[0].strides,
                      np.array([t.guard for t in ts]), guard_bad,
                      P.reshape(C * size, K), D.reshape(C * size, K), E.reshape(C * size, K),
                      bad, _const(cmds))
