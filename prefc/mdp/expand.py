"""Expanding blocks of states of a :class:`SymbolicModel` (DESIGN.md §2, §3).

Semantics (PRISM-like, but *synchronous*: every module steps at every time step). For a
controller action ``a`` in state ``s``: each module with ``[a]`` commands takes one of its
enabled ``[a]`` commands (several enabled = nondeterminism, one choice per combination; none
enabled = ``a`` is not enabled in ``s``); every other module takes its enabled ``[]`` command
(at most one may be enabled, E0510; none = the module stays put). The joint distribution is
the product of the modules' branch distributions; a branch ``end`` leads to s⊥ with its
probability. In a state where a ``terminate when`` condition holds the only choice is the
implicit action ``end`` (to s⊥ with probability 1).

Valuations are mixed-radix int64 codes and expressions are numpy closures
(:mod:`prefc.spec.expr`): a block of states is expanded with no Python work per state or
transition. Commands met in several blocks are read from lookup tables over the variables
they read (:mod:`prefc.mdp.tables`), a whole action at once where its modules' commands
allow it (:mod:`prefc.mdp.stacked`), so that a small block costs little. The result for
one state does not depend on the other states of its block, so the explorer
(:mod:`prefc.mdp.explore`) may group states into blocks as it likes.
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np

from prefc.base.diagnostics import Label, Reporter
from prefc.base.source import Span
from prefc.mdp.codes import FLOAT_EXACT, decode_codes
from prefc.mdp.combine import Slots, enabled_pairs, gather_slots, merged_rows
from prefc.mdp.keys import TableKeys
from prefc.mdp.stacked import stacked_choices
from prefc.mdp.tables import (
    CommandList,
    CommandTable,
    GuardTable,
    StackTable,
    UpdatePart,
    build_guard,
    build_split,
    build_stack,
    build_table,
    read_variables,
    retry,
    table_limit,
)
from prefc.spec.model import (
    END_ACTION,
    PROB_TOLERANCE,
    Branch,
    Command,
    Module,
    SymbolicModel,
    command_head,
)
from prefc.spec.values import CExpr, Env, EvalError, failed_states, format_value

EXACT_VALUES_LIMIT = 256  # more distinct values of a probability in one block: not exact
Record = tuple[Command, Branch | None, np.ndarray, np.ndarray | None]


def _plain_probability(value: object) -> bool:
    """Whether a constant probability needs no check per state (finite, not negative)."""
    x = float(value)  # type: ignore[arg-type]
    return math.isfinite(x) and x >= 0


class Columns(dict):
    """A block's variable columns, each decoded from the state codes (or taken from the
    parent block's) the first time an expression reads it."""

    def __init__(self, decode_one, codes: np.ndarray | None = None,
                 parent: Columns | None = None, idx: np.ndarray | None = None):
        super().__init__()
        self.decode_one, self.codes, self.parent, self.idx = decode_one, codes, parent, idx

    def __missing__(self, name: str) -> np.ndarray:
        if self.parent is not None:
            col = self.parent[name][self.idx]
        else:
            col = self.decode_one(self.codes, name)
        self[name] = col
        return col


class BlockEnv(Env):
    """An :class:`Env` whose columns are decoded lazily (:class:`Columns`)."""

    def take(self, idx: np.ndarray) -> Env:
        cols = self.cols
        assert isinstance(cols, Columns)
        return BlockEnv(int(idx.shape[0]), Columns(cols.decode_one, parent=cols, idx=idx))


class Expander:
    """Expands blocks of state codes; reports diagnostics to ``reporter``.

    Exactness of the probabilities (a common denominator per module) is tracked per block
    as it always was, unless ``record`` is a list: then every checked branch probability is
    appended to it as ``(command, branch, rows, values)`` (values None for a constant), and
    the rows where each command of a synchronised combination is enabled as ``(command, None,
    rows, None)``, for the caller to account for once it knows which states are reachable.
    """

    def __init__(self, model: SymbolicModel, reporter: Reporter):
        self.m = model
        self.reporter = reporter
        self.record: list[Record] | None = None
        # commands (ids) whose constant probabilities the recording caller has seen used
        # on a reachable state: their further uses need no records
        self.settled: set[int] = set()
        self.settled_stacks: set[tuple[int, int]] = set()  # (module, action): all settled
        self.names = [v.name for v in model.variables]
        self.position = {n: i for i, n in enumerate(self.names)}
        self.lo = np.array([v.lo for v in model.variables], dtype=np.int64)
        self.radix = np.array([v.radix for v in model.variables], dtype=np.int64)
        self.mult = np.array([v.mult for v in model.variables], dtype=np.int64)
        self.space = int(self.mult[0] * self.radix[0]) if len(self.mult) else 1
        self.lo_i, self.radix_i, self.mult_i = (a.tolist() for a in (self.lo, self.radix,
                                                                     self.mult))
        self.radix_f, self.mult_f = ([float(x) for x in a] for a in (self.radix_i,
                                                                     self.mult_i))
        self.reported: set[tuple[str, int]] = set()
        self.found = False
        self.exact_ok = True
        self.dens = [1] * len(model.modules)
        self.tables: dict[int, CommandTable | None] = {}
        self.uses: dict[object, int] = {}
        self.read_sets: dict[int, set[int]] = {}
        # guards and commands evaluated from their expressions (not from tables) so far: the
        # cost of a block that does not shrink with the block
        self.evaluated = 0
        self.guards: dict[object, GuardTable | None] = {}
        self.keys = TableKeys(self.radix, self.mult)
        self.stacks: dict[tuple[int, int], StackTable | CommandList | None] = {}
        fan = 0
        for ai in range(len(model.actions)):
            k = 1
            for mod in model.modules:
                cmds = mod.sync.get(ai, mod.env)
                k *= max([len(c.branches) for c in cmds] + [1]) * max(1, len(mod.sync.get(ai, [])))
            fan += k
        self.fan = fan  # an upper bound on the transition entries of one state

    # -- codes <-> valuations
    def decode(self, codes: np.ndarray, extra: int = 0) -> np.ndarray:
        """The valuations of the codes ``codes`` (:func:`decode_codes`)."""
        return decode_codes(codes, self.lo, self.radix, extra)

    def decode_one(self, codes: np.ndarray, name: str) -> np.ndarray:
        """The column of variable ``name`` of the states ``codes``."""
        i = self.position[name]
        m, r = self.mult_f[i], self.radix_f[i]
        if self.space <= FLOAT_EXACT:
            q = np.floor(codes / m) if m != 1 else codes.astype(np.float64)
            if i:
                q = q - np.floor(q / r) * r
            return q.astype(np.int64) + self.lo_i[i]
        q = codes // self.mult_i[i] if m != 1 else codes
        return (q % self.radix_i[i] if i else q) + self.lo_i[i]

    def env(self, codes: np.ndarray) -> Env:
        return BlockEnv(len(codes), Columns(self.decode_one, codes))

    def describe(self, env: Env, j: int) -> str:
        parts = []
        for v in self.m.variables:
            x = int(env.cols[v.name][j])
            parts.append(f"{v.name}={('true' if x else 'false') if v.type == 'bool' else x}")
        return "(" + ", ".join(parts) + ")"

    def eval(self, c: CExpr, env: Env, need: np.ndarray | None = None):
        """``c`` on every state of ``env``, and the mask of the states where its evaluation
        failed (None if nowhere); failures where ``need`` holds are reported (E0509)."""
        value, errs = env.evaluate(c, need)
        for span, message, help_, bad in errs:
            self.report("E0509", message, span, env, int(np.argmax(bad)), help=help_)
        return value, failed_states(errs)

    def report(self, code: str, message: str, span: Span, env: Env, j: int, **kw) -> None:
        key = (code, span.start)
        self.found = True
        if key in self.reported:
            return
        self.reported.add(key)
        self.reporter.error(code, f"{message} in state {self.describe(env, j)}", span, **kw)

    # -- one command on the states where it is enabled
    def command_slots(self, cmd: Command, env: Env, rows: np.ndarray) -> Slots:
        """``cmd`` on the block ``env`` (at positions ``rows`` of the expanded block)."""
        self.evaluated += 1
        n = env.n
        K = len(cmd.branches)
        P = np.empty((K, n))
        D = np.zeros((K, n), dtype=np.int64)
        E = np.zeros((K, n), dtype=bool)
        unknown = np.zeros(n, dtype=bool)  # a probability failed here: already reported
        for k, br in enumerate(cmd.branches):
            if br.prob is None:
                P[k] = 1.0
            elif br.prob.is_const and _plain_probability(br.prob.const):
                P[k] = float(br.prob.const)  # type: ignore[arg-type]
                self.account(br, P[k], env, cmd, rows)
            else:
                p, failed = self.eval(br.prob, env)
                p = p.astype(np.float64, copy=False)
                if failed is not None:
                    p = np.where(failed, 0.0, p)
                    unknown |= failed
                unknown |= ~np.isfinite(p)
                P[k] = p
                if br.prob.type != "error":
                    self._check_prob(br, p, env, cmd, rows)
            if br.end:
                E[k] = True
                continue
            used = P[k] > 0
            for up in br.updates:
                var = self.m.variables[up.var]
                new, failed = self.eval(up.value, env, used)
                new = new.astype(np.int64, copy=False)
                if failed is None and var.lo <= up.value.lo and up.value.hi <= var.hi:
                    D[k] += (new - env.cols[var.name]) * var.mult  # in range: no check
                    continue
                bad = (new < var.lo) | (new > var.hi)
                bad &= used if failed is None else used & ~failed
                if bad.any():
                    j = int(np.argmax(bad))
                    shown = format_value(int(new[j]), var.type)
                    self.report(
                        "E0504",
                        f"`{var.name}` would become {shown}, outside [{var.lo}..{var.hi}],",
                        up.node.span,
                        env,
                        j,
                        help="guard the command or clamp the value with min/max",
                    )
                    new = np.clip(new, var.lo, var.hi)
                D[k] += (new - env.cols[var.name]) * var.mult
        total = P.sum(axis=0)
        bad = (np.abs(total - 1.0) > PROB_TOLERANCE) & ~unknown
        if bad.any():
            j = int(np.argmax(bad))
            self.report(
                "E0502",
                f"the probabilities of this command sum to {total[j]:.12g}",
                command_head(cmd.node),
                env,
                j,
            )
        return Slots(P, D, E)

    def _check_prob(self, br: Branch, p: np.ndarray, env: Env, cmd: Command,
                    rows: np.ndarray) -> None:
        assert br.prob is not None
        bad = ~np.isfinite(p)
        if bad.any():
            j = int(np.argmax(bad))
            self.report(
                "E0509",
                "the probability cannot be evaluated (division by zero?)",
                br.prob.span,
                env,
                j,
            )
            p[bad] = 0.0
        neg = p < 0
        if neg.any():
            j = int(np.argmax(neg))
            self.report("E0503", f"the probability is negative ({p[j]:.12g})", br.prob.span, env, j)
        self.account(br, p, env, cmd, rows)

    def account(self, br: Branch, p: np.ndarray, env: Env, cmd: Command,
                   rows: np.ndarray) -> None:
        """Account for the values of ``br``'s probability (a common denominator per module),
        or record them (:attr:`record`)."""
        mod = cmd.module
        assert br.prob is not None
        if not self.exact_ok:
            return
        if self.record is not None:
            if not (br.prob.is_const and id(cmd) in self.settled):
                self.record.append((cmd, br, rows, None if br.prob.is_const else p))
            return
        if br.prob.is_const:
            self._add_den(mod, Fraction(br.prob.const))  # type: ignore[arg-type]
            return
        values, first = np.unique(p, return_index=True)
        if len(values) > EXACT_VALUES_LIMIT:
            self.exact_ok = False
            return
        for j in first.tolist():
            vals = {name: int(env.cols[name][j]) for name in self.names}
            try:
                exact = Fraction(br.prob.exact(vals))
            except (EvalError, ValueError, ZeroDivisionError, OverflowError):
                self.exact_ok = False
                return
            self._add_den(mod, exact)

    def _add_den(self, mod: int, value: Fraction) -> None:
        self.dens[mod] = math.lcm(self.dens[mod], value.denominator)
        if self.dens[mod] > 10**9:
            self.exact_ok = False

    # -- tabulated commands (prefc.mdp.tables)
    def _table(self, cmd: Command) -> CommandTable | None:
        """``cmd``'s table, built once the command has been evaluated in a few blocks."""
        return self._tabulated(self.tables, id(cmd), lambda limit: build_table(
            self.m, cmd, None, limit, self.reads) or build_split(self.m, cmd, limit))

    def stack(self, mi: int, ai: int) -> StackTable | CommandList | None:
        """Module ``mi``'s stacked table for action ``ai``, built after a few blocks; the
        commands of a :class:`CommandList` with only their guards tabulated are tried again,
        with the larger limits later blocks allow."""
        got = self.stacks.get((mi, ai))
        if isinstance(got, CommandList):
            if got.flat is None and any(isinstance(t, GuardTable) for t in got.tables):
                self._upgrade(got, (mi, ai))
            return got
        return self._tabulated(self.stacks, (mi, ai), lambda limit: build_stack(
            self.m, self.m.modules[mi].sync[ai], limit, reads=self.reads))

    def _upgrade(self, got: CommandList, key: tuple[int, int]) -> None:
        """Tabulate the guard-only commands of ``got`` whole, at the blocks :func:`retry`
        names, where their variables have at most :func:`table_limit` valuations."""
        uses = self.uses.get(key, 0) + 1
        self.uses[key] = uses
        if not retry(uses):
            return
        cmds = self.m.modules[key[0]].sync[key[1]]
        for c, t in enumerate(got.tables):
            if isinstance(t, GuardTable):
                whole = build_table(self.m, cmds[c], None, table_limit(uses), self.reads)
                if whole is not None:
                    got.tables[c] = whole

    def reads(self, model: SymbolicModel, cmd: Command) -> set[int]:
        """The variables ``cmd`` reads or writes (:func:`read_variables`, once each)."""
        got = self.read_sets.get(id(cmd))
        if got is None:
            got = self.read_sets[id(cmd)] = read_variables(model, cmd)
        return got

    def _tabulated(self, cache: dict, key: object, build):
        """The table of ``key`` in ``cache``, (re)built at the blocks :func:`retry` names
        with the limit :func:`table_limit` gives then."""
        got = cache.get(key)
        if got is not None:
            return got
        uses = self.uses.get(key, 0) + 1
        self.uses[key] = uses
        if retry(uses):
            got = cache[key] = build(table_limit(uses))
        return got

    def table_key(self, env: Env, t: CommandTable | GuardTable | StackTable | UpdatePart
                  ) -> np.ndarray:
        """Each state's index into ``t`` (cached on the block; :mod:`prefc.mdp.keys`)."""
        cols = env.cols
        root = isinstance(cols, Columns) and cols.parent is None
        return self.keys.key(env, t, cols.codes if root else None)  # type: ignore[union-attr]

    def laid_keys(self, env: Env, name: object, tables: list, offsets: np.ndarray
                  ) -> np.ndarray:
        """The keys of ``tables`` laid end to end on the block (tables x states)."""
        cols = env.cols
        root = isinstance(cols, Columns) and cols.parent is None
        return self.keys.laid(env, name, tables, offsets,
                              cols.codes if root else None)  # type: ignore[union-attr]

    def slots(self, cmd: Command, env: Env, idx: np.ndarray) -> Slots:
        """``cmd`` on the states at positions ``idx`` of ``env`` (from its table if it has
        one and nothing there needs reporting, else from its expressions)."""
        t = self.tables.get(id(cmd))
        if t is not None:
            k = self.table_key(env, t)[idx]
            D = self.part_changes(env, t, idx)
            if D is not None and (t.bad is None or not t.bad[k].any()):
                P, E = t.P[:, k], t.E[:, k]
                D = t.D[:, k] if D is True else D
                sub = None
                for j, br in enumerate(cmd.branches):
                    if br.prob is not None and self.exact_ok:
                        sub = env.take(idx) if sub is None else sub
                        self.account(br, P[j], sub, cmd, idx)
                return Slots(P, D, E)
        return self.command_slots(cmd, env.take(idx), idx)

    def part_changes(self, env: Env, t: CommandTable, idx: np.ndarray
                     ) -> np.ndarray | bool | None:
        """The code changes of ``t``'s update parts at the states ``idx`` of ``env``
        (branches x states), True if it has none, None if one would report something."""
        if not t.parts:
            return True
        D = None
        for part in t.parts:
            k = self.table_key(env, part)[idx]
            if part.bad is not None and part.bad[k].any():
                return None
            D = part.D[:, k] if D is None else D + part.D[:, k]
        return D

    def _guard(self, cmd: Command, env: Env, active: np.ndarray) -> np.ndarray:
        """Where ``cmd`` is enabled among the active states (its guard needed only there)."""
        if cmd.guard.type == "error":
            return active & False
        t: CommandTable | GuardTable | None = self._table(cmd)
        if t is None:
            t = self._tabulated(self.guards, ("guard", id(cmd)),
                                lambda limit: build_guard(self.m, cmd, limit))
        if t is not None:
            k = self.table_key(env, t)
            if t.guard_bad is None or not (t.guard_bad[k] & active).any():
                return t.guard[k] & active
        self.evaluated += 1
        g, failed = self.eval(cmd.guard, env, active)
        g = g & active
        return g if failed is None else g & ~failed

    # -- a module's `[]` step on every active state
    def env_slots(self, mod: Module, env: Env, active: np.ndarray, codes: np.ndarray) -> Slots:
        n = env.n
        if not mod.env:
            return Slots(np.ones((1, n)), np.zeros((1, n), np.int64), np.zeros((1, n), bool))
        guards = [self._guard(c, env, active) for c in mod.env]
        count = np.sum(guards, axis=0)
        over = count > 1
        if over.any():
            j = int(np.argmax(over))
            both = [c for c, g in zip(mod.env, guards, strict=True) if g[j]]
            self.report(
                "E0510",
                f"module `{mod.name}` has {int(count[j])} enabled `[]` commands",
                command_head(both[1].node),
                env,
                j,
                labels=[Label(command_head(both[0].node), "also enabled")],
                help="name the actions (e.g. `[left]`, `[right]`) if the robot chooses "
                "between them; a `[]` command steps with every action, so the guards of one "
                "module's `[]` commands must be disjoint",
            )
        K = max(len(c.branches) for c in mod.env)
        P = np.zeros((K, n))
        P[0] = 1.0
        D = np.zeros((K, n), dtype=np.int64)
        E = np.zeros((K, n), dtype=bool)
        for c, g in zip(mod.env, guards, strict=True):
            idx = np.flatnonzero(g)
            if not len(idx):
                continue
            s = self.slots(c, env, idx)
            k = s.P.shape[0]
            P[:, idx] = 0.0
            P[:k, idx], D[:k, idx], E[:k, idx] = s.P, s.D, s.E
        return Slots(P, D, E)

    @staticmethod
    def _entries(parts: list[list[np.ndarray]], group_action: list[int], ai: int,
                 state: np.ndarray, rank: np.ndarray, n_combos: int, P: np.ndarray,
                 D: np.ndarray, E: np.ndarray) -> None:
        """Append an action's transition entries (state, group, successor, probability)."""
        kk, jj = np.nonzero(P > 0)
        parts[0].append(state[jj])
        parts[1].append(len(group_action) + rank[jj])
        parts[2].append(np.where(E[kk, jj], -1, D[kk, jj]))
        parts[3].append(P[kk, jj])
        group_action.extend([ai] * n_combos)

    # -- expand a block of states: rows (state, group) and their merged successors
    def expand(self, codes: np.ndarray):
        """The choices of the states ``codes``: ``(row_state, row_action, indptr, succ, prob,
        dead)`` with rows sorted by (state position, action, combination), the successor codes
        of a row sorted (-1 for s⊥, equal successors merged), and the mask of the active
        states without any choice (deadlocks)."""
        n = len(codes)
        env = self.env(codes)
        m = self.m
        terminating = np.zeros(n, dtype=bool)
        for t in m.terminate:
            if t.type != "error":
                value, failed = self.eval(t, env)
                terminating |= value if failed is None else value & ~failed
        active = ~terminating
        # `[]` steps of every module that does not synchronise on every action (computed
        # eagerly, so overlapping `[]` commands are reported wherever they are reachable)
        n_act = len(m.actions) - (1 if m.terminate else 0)
        env_cache: dict[int, Slots] = {
            mi: self.env_slots(mod, env, active, codes)
            for mi, mod in enumerate(m.modules)
            if mod.env and len(mod.sync) < n_act
        }
        parts: list[list[np.ndarray]] = [[], [], [], []]
        st_parts, grp_parts, succ_parts, prob_parts = parts
        group_action: list[int] = []
        for ai in range(len(m.actions)):
            if (m.actions[ai] == END_ACTION and m.terminate) or ai == m.deadlock_action:
                continue
            sync_mods = [mi for mi, mod in enumerate(m.modules) if ai in mod.sync]
            got = None
            if not any(mod.env for mi, mod in enumerate(m.modules) if mi not in sync_mods):
                got = stacked_choices(self, ai, sync_mods, env, active, codes)
            if got is not None:
                state, rank, n_combos, P, D, E = got
                if n_combos:
                    self._entries(parts, group_action, ai, state, rank, n_combos, P, D, E)
                continue
            per_cmd: dict[int, tuple[np.ndarray, np.ndarray, Slots | None]] = {}
            cmd_lists = []
            for mi in sync_mods:
                lst = []
                for c in m.modules[mi].sync[ai]:
                    g = self._guard(c, env, active)
                    lst.append(c)
                    per_cmd[id(c)] = (g, np.flatnonzero(g), None)
                cmd_lists.append(lst)
            state, choice, rank = enabled_pairs(cmd_lists, per_cmd, active)
            if not len(state):
                continue
            n_combos = int(rank[-1]) + 1
            starts = np.flatnonzero(np.concatenate([[True], rank[1:] != rank[:-1]]))
            # each command's distribution, computed in the order the combinations meet them
            first_seen: dict[tuple[int, int], None] = {}
            for col in choice[:, starts].T.tolist():
                for j, k in enumerate(col):
                    first_seen.setdefault((j, k), None)
            for j, k in first_seen:
                c = cmd_lists[j][k]
                g, gidx, slots = per_cmd[id(c)]
                if slots is None:
                    per_cmd[id(c)] = (g, gidx, self.slots(c, env, gidx))
            slot_sets = [gather_slots(cmd_lists[j], choice[j], state, per_cmd,
                                      record=self.record, whole=len(cmd_lists) == 1)
                         for j in range(len(cmd_lists))]
            for mi, mod in enumerate(m.modules):
                if ai in mod.sync or not mod.env:
                    continue
                slot_sets.append(env_cache[mi].take(state))
            if len(slot_sets) == 1:  # one module's command: its distribution as it is
                P, D, E = slot_sets[0].P, codes[state][None, :] + slot_sets[0].D, slot_sets[0].E
                slot_sets = []
            else:
                P = np.ones((1, len(state)))
                D = codes[state][None, :].copy()
                E = np.zeros((1, len(state)), dtype=bool)
            for s in slot_sets:
                k1, k2 = P.shape[0], s.P.shape[0]
                P = (P[:, None, :] * s.P[None, :, :]).reshape(k1 * k2, -1)
                D = (D[:, None, :] + s.D[None, :, :]).reshape(k1 * k2, -1)
                E = (E[:, None, :] | s.E[None, :, :]).reshape(k1 * k2, -1)
                live = (P > 0).any(axis=1)
                if not live.all():
                    P, D, E = P[live], D[live], E[live]
            self._entries(parts, group_action, ai, state, rank, n_combos, P, D, E)
        if m.deadlock_action is not None:  # PRISM: a deadlock state loops on itself
            has = np.zeros(n, dtype=bool)
            for part in st_parts:
                has[part] = True
            didx = np.flatnonzero(active & ~has)
            if len(didx):
                st_parts.append(didx)
                grp_parts.append(np.full(len(didx), len(group_action), dtype=np.int64))
                succ_parts.append(codes[didx])
                prob_parts.append(np.ones(len(didx)))
                group_action.append(m.deadlock_action)
        if terminating.any():
            tidx = np.flatnonzero(terminating)
            st_parts.append(tidx)
            grp_parts.append(np.full(len(tidx), len(group_action), dtype=np.int64))
            succ_parts.append(np.full(len(tidx), -1, dtype=np.int64))
            prob_parts.append(np.ones(len(tidx)))
            group_action.append(m.actions.index(END_ACTION))
        row_state, row_action, indptr, succ, prob = merged_rows(parts, group_action,
                                                                self.space)
        # deadlocks: active states without any choice
        has = np.zeros(n, dtype=bool)
        has[row_state] = True
        if m.deadlock_action is not None:  # the self-loops: still reported, as a note
            has[row_state[row_action == m.deadlock_action]] = False
        return row_state, row_action, indptr, succ, prob, ~has

