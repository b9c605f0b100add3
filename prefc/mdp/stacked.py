"""An action's choices on a block from the stacked tables of its modules' commands
(:class:`~prefc.mdp.tables.StackTable`): one gather per module gives every command's guard,
one more every enabled pair's distribution, whatever the number of commands.

Used when every module that synchronises on the action has a stacked table, no `[]` command
of another module steps along, and nothing in the block needs reporting; otherwise the
expander evaluates the commands one by one (and reports), with the same result.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from prefc.mdp.codes import distinct
from prefc.mdp.combine import joined_pairs
from prefc.mdp.tables import (
    CommandList,
    CommandTable,
    FlatTables,
    GuardTable,
    StackTable,
    flat_tables,
)
from prefc.spec.model import Command
from prefc.spec.values import Env

if TYPE_CHECKING:
    from prefc.mdp.expand import Expander

Choices = tuple[np.ndarray, np.ndarray, int, np.ndarray, np.ndarray, np.ndarray]


def stacked_choices(ex: Expander, ai: int, mods: list[int], env: Env, active: np.ndarray,
                    codes: np.ndarray) -> Choices | None:
    """``(state, rank, combinations, P, D, E)`` of action ``ai`` as the expander's command
    by command path gives them (``D`` the successor codes), or None to take that path."""
    stacks: list[StackTable | CommandList] = []
    for mi in mods:
        st = ex.stack(mi, ai)
        if st is None:
            return None
        stacks.append(st)
    if len(stacks) > 1 and not all(st.const for st in stacks):
        return None  # the level explorer counts such values where a guard holds
    keys, guards = [], []
    for st in stacks:
        got = _guards(ex, st, env, active)
        if got is None:
            return None
        keys.append(got[0])
        guards.append(got[1])
    if not all(g.any() for g in guards):  # no combination: nothing evaluated, or reported
        return _none()
    if any(_bad(ex, env, st, key, g) for st, key, g in zip(stacks, keys, guards, strict=True)):
        return None
    if math.prod(g.shape[0] for g in guards) >= 1 << 62:
        return None
    if len(stacks) == 1:
        cmd_idx, state = np.nonzero(guards[0])
        choice = cmd_idx[None, :]
        first = np.concatenate([[True], cmd_idx[1:] != cmd_idx[:-1]]) if len(cmd_idx) \
            else np.empty(0, dtype=bool)
        rank = np.cumsum(first) - 1
    else:
        state, choice, rank = joined_pairs(guards, active)
    if not len(state):
        return _none()
    slot_sets = []
    for j, st in enumerate(stacks):
        cmds = ex.m.modules[mods[j]].sync[ai]
        slot_sets.append(_slots(ex, cmds, st, keys[j], guards[j], choice[j], state, env))
        if (ex.exact_ok or ex.record is not None) and not _settled(ex, mods[j], ai, cmds):
            _account(ex, cmds, st, choice[j], state, slot_sets[-1][0], env, len(stacks) == 1)
    P, D, E = slot_sets[0]
    D = codes[state][None, :] + D
    for P2, D2, E2 in slot_sets[1:]:
        k1, k2 = P.shape[0], P2.shape[0]
        P = (P[:, None, :] * P2[None, :, :]).reshape(k1 * k2, -1)
        D = (D[:, None, :] + D2[None, :, :]).reshape(k1 * k2, -1)
        E = (E[:, None, :] | E2[None, :, :]).reshape(k1 * k2, -1)
        live = (P > 0).any(axis=1)
        if not live.all():
            P, D, E = P[live], D[live], E[live]
    return state, rank, int(rank[-1]) + 1, P, D, E


def _none() -> Choices:
    empty = np.empty(0, dtype=np.int64)
    return empty, empty, 0, np.empty((0, 0)), np.empty((0, 0), np.int64), \
        np.empty((0, 0), bool)


def _guards(ex: Expander, st: StackTable | CommandList, env: Env, active: np.ndarray
            ) -> tuple[object, np.ndarray] | None:
    """The keys of the block into ``st`` and where each command is enabled (commands x
    states), or None if evaluating a guard would report something."""
    if isinstance(st, StackTable):
        key = ex.table_key(env, st)
        if st.guard_bad is not None and (st.guard_bad[:, key] & active[None, :]).any():
            return None
        return key, st.guard[:, key] & active[None, :]
    flat = flat_tables(st)
    if flat is not None:
        rows = _flat_rows(ex, st, flat, env)
        if flat.guard_bad is not None and (flat.guard_bad[rows] & active[None, :]).any():
            return None
        return rows, flat.guard[rows] & active[None, :]
    keys = [ex.table_key(env, t) for t in st.tables]
    g = np.empty((len(keys), env.n), dtype=bool)
    for c, (t, k) in enumerate(zip(st.tables, keys, strict=True)):
        if t.guard_bad is not None and (t.guard_bad[k] & active).any():
            return None
        np.logical_and(t.guard[k], active, out=g[c])
    return keys, g


def _flat_rows(ex: Expander, st: CommandList, flat: FlatTables, env: Env) -> np.ndarray:
    """Each command's row in ``flat`` at each state of the block (commands x states)."""
    ck = ("flat rows", id(flat))
    got = env.cache.get(ck)
    if got is None:
        got = env.cache[ck] = ex.laid_keys(env, ck, st.tables, flat.offsets)
    return got


def _bad(ex: Expander, env: Env, st: StackTable | CommandList, key, g: np.ndarray) -> bool:
    """Whether evaluating a command where it is enabled would report something."""
    if isinstance(st, StackTable):
        return st.bad is not None and bool((st.bad[:, key] & g).any())
    if st.flat is not None:
        if st.flat.bad is not None and bool((st.flat.bad[key] & g).any()):
            return True
        return any(_bad_parts(ex, env, st.tables[c], g[c]) for c in st.flat.split)
    for c, (t, k) in enumerate(zip(st.tables, key, strict=True)):
        if not isinstance(t, CommandTable):
            continue
        if t.bad is not None and bool((t.bad[k] & g[c]).any()):
            return True
        if _bad_parts(ex, env, t, g[c]):
            return True
    return False


def _bad_parts(ex: Expander, env: Env, t: CommandTable | GuardTable, g: np.ndarray) -> bool:
    """Whether an update part of ``t`` fails or leaves a range where ``g`` holds."""
    if isinstance(t, CommandTable):
        for part in t.parts:
            if part.bad is not None and bool((part.bad[ex.table_key(env, part)] & g).any()):
                return True
    return False


def _slots(ex: Expander, cmds: list[Command], st: StackTable | CommandList, key,
           guard: np.ndarray, choice: np.ndarray, state: np.ndarray, env: Env
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each pair's command's distribution (P, D, E: branches x pairs, padded); a command
    with only its guard tabulated is evaluated where it is enabled, as the expander does."""
    if isinstance(st, StackTable):
        rows = choice * st.guard.shape[1] + key[state]
        return st.P[rows].T, st.D[rows].T, st.E[rows].T
    if st.flat is not None:
        rows = key[choice, state]
        P, D, E = st.flat.P[rows].T, st.flat.D[rows].T, st.flat.E[rows].T
        for c in st.flat.split:  # the code changes of split tables from their parts
            sel = np.flatnonzero(choice == c)
            if len(sel):
                t = st.tables[c]
                assert isinstance(t, CommandTable)
                part = ex.part_changes(env, t, state[sel])
                assert isinstance(part, np.ndarray)
                D[:part.shape[0], sel] += part
        return P, D, E
    K = max(len(c.branches) for c in cmds)
    n = len(state)
    P, D, E = np.zeros((K, n)), np.zeros((K, n), np.int64), np.zeros((K, n), bool)
    order = np.argsort(choice, kind="stable")
    used = distinct(choice)
    bounds = np.searchsorted(choice[order], np.append(used, used[-1] + 1))
    for i, c in enumerate(used.tolist()):
        sel = order[bounds[i]:bounds[i + 1]]
        t = st.tables[c]
        if isinstance(t, CommandTable):
            at = state[sel]
            k = key[c][at]
            P_c, E_c = t.P[:, k], t.E[:, k]
            D_c = t.D[:, k] if not t.parts else ex.part_changes(env, t, at)
        else:
            gidx = np.flatnonzero(guard[c])
            s = ex.slots(cmds[c], env, gidx)
            pos = np.searchsorted(gidx, state[sel])
            P_c, D_c, E_c = s.P[:, pos], s.D[:, pos], s.E[:, pos]
        kc = P_c.shape[0]
        P[:kc, sel], D[:kc, sel], E[:kc, sel] = P_c, D_c, E_c
    return P, D, E


def _settled(ex: Expander, mi: int, ai: int, cmds: list[Command]) -> bool:
    """Whether accounting for the commands would do nothing: every one is settled (its
    constant probabilities seen used on a reachable state) and has no other probability."""
    if (mi, ai) in ex.settled_stacks:
        return True
    if all(id(c) in ex.settled and all(br.prob is None or br.prob.is_const
                                       for br in c.branches) for c in cmds):
        ex.settled_stacks.add((mi, ai))
        return True
    return False


def _account(ex: Expander, cmds: list[Command], st: StackTable | CommandList,
             choice: np.ndarray, state: np.ndarray, P: np.ndarray, env: Env, whole: bool
             ) -> None:
    """The exactness accounting (or records) of each command used, as the command by
    command path makes it: its probabilities and the states where it is taken."""
    used = distinct(choice)
    bounds = np.searchsorted(choice, np.append(used, used[-1] + 1)) if whole else None
    for i, k in enumerate(used.tolist()):
        if bounds is not None:
            sel: slice | np.ndarray = slice(int(bounds[i]), int(bounds[i + 1]))
        else:
            sel = np.flatnonzero(choice == k)
        rows = state[sel]
        cmd = cmds[k]
        sub = None
        # a command evaluated from its expressions has accounted for its probabilities
        tabulated = isinstance(st, StackTable) or isinstance(st.tables[k], CommandTable)
        settled = id(cmd) in ex.settled  # its constant probabilities need no more records
        for b, br in enumerate(cmd.branches if tabulated else ()):
            if br.prob is not None and ex.exact_ok and not (settled and br.prob.is_const):
                sub = env.take(rows) if sub is None else sub
                ex.account(br, P[b, sel], sub, cmd, rows)
        if ex.record is not None and not settled:
            ex.record.append((cmd, None, rows, None))
