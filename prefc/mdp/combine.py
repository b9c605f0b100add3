"""Joining the commands of synchronising modules on a block of states (DESIGN.md §3):
the enabled (state, combination) pairs of an action, and each module's outcome distribution
(:class:`Slots`) on those pairs."""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from prefc.mdp.codes import distinct
from prefc.spec.model import Command


@dataclass
class Slots:
    """A module's outcome distribution on a block of states: K slots x n states."""

    P: np.ndarray  # float64 (K, n)
    D: np.ndarray  # int64 (K, n): change of the state code
    E: np.ndarray  # bool (K, n): goes to s⊥

    def take(self, pos: np.ndarray) -> Slots:
        return Slots(self.P[:, pos], self.D[:, pos], self.E[:, pos])


def enabled_pairs(cmd_lists: list[list[Command]], per_cmd: dict, active: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The enabled (state, combination) pairs of one command per synchronising module:
    ``(state, choice, rank)`` sorted by combination (``itertools.product`` order), then
    state; ``choice[j]`` is the command index of module j, ``rank`` the combination's
    number among those enabled somewhere. Only enabled (state, command) pairs are joined,
    so the cost follows the enabled combinations, not the product of the command counts."""
    sizes = [len(lst) for lst in cmd_lists]
    if math.prod(sizes) >= 1 << 62:  # too many to number: one combination at a time
        states, choices = [], []
        for combo in itertools.product(*(range(k) for k in sizes)):
            mask = active.copy()
            for lst, k in zip(cmd_lists, combo, strict=True):
                mask &= per_cmd[id(lst[k])][0]
            idx = np.flatnonzero(mask)
            if len(idx):
                states.append(idx)
                choices.append(np.repeat(np.array(combo, np.int64)[:, None], len(idx), 1))
        if not states:
            return (np.empty(0, np.int64), np.empty((len(sizes), 0), np.int64),
                    np.empty(0, np.int64))
        lens = [len(x) for x in states]
        return (np.concatenate(states), np.concatenate(choices, axis=1),
                np.repeat(np.arange(len(states)), lens))
    if len(cmd_lists) == 1:  # one module (e.g. PRISM's unlabelled commands): no join
        parts = [(k, per_cmd[id(c)][1]) for k, c in enumerate(cmd_lists[0])]
        parts = [(k, idx) for k, idx in parts if len(idx)]
        if not parts:
            return (np.empty(0, np.int64), np.empty((1, 0), np.int64),
                    np.empty(0, np.int64))
        lens = [len(idx) for _, idx in parts]
        return (np.concatenate([idx for _, idx in parts]),
                np.repeat(np.array([k for k, _ in parts], np.int64), lens)[None, :],
                np.repeat(np.arange(len(parts)), lens))
    return joined_pairs([np.array([per_cmd[id(c)][0] for c in lst]) for lst in cmd_lists],
                        active)


def joined_pairs(guards: list[np.ndarray], active: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`enabled_pairs` of several modules from each module's (commands, states)
    matrix of where its commands are enabled."""
    n = len(active)
    sizes = [g.shape[0] for g in guards]
    joint = active.copy()
    for g in guards:  # the states where every module has an enabled command
        joint &= g.any(axis=0)
    state = np.flatnonzero(joint)
    if not len(state):
        return state, np.empty((len(sizes), 0), np.int64), state
    code = np.zeros(len(state), dtype=np.int64)
    at = [g[:, state] for g in guards]
    # one command per module and state (each has at least one there)
    if all(np.count_nonzero(a) == len(state) for a in at):
        picks = np.empty((len(sizes), len(state)), dtype=np.int64)
        for j, (a, size) in enumerate(zip(at, sizes, strict=True)):
            picks[j] = a.argmax(axis=0)
            code = code * size + picks[j]
        order = np.argsort(code, kind="stable")  # as below, without decoding the code
        code = code[order]
        rank = np.zeros(len(code), dtype=np.int64)
        np.cumsum(code[1:] != code[:-1], out=rank[1:])
        return state[order], picks[:, order], rank
    else:
        for g, size in zip(guards, sizes, strict=True):
            at_state, at_cmd = np.nonzero(g.T)  # the enabled pairs, by state
            per_state = np.bincount(at_state, minlength=n)
            count = per_state[state]
            first = (np.cumsum(per_state) - per_state)[state]
            reps = np.repeat(np.arange(len(state)), count)
            offset = np.arange(len(reps)) - np.repeat(np.cumsum(count) - count, count)
            state, code = state[reps], code[reps] * size + at_cmd[first[reps] + offset]
    # the pairs come by state already: a stable sort by combination is lexsort((state, code))
    order = np.argsort(code, kind="stable")
    state, code = state[order], code[order]
    rank = np.zeros(len(code), dtype=np.int64)
    np.cumsum(code[1:] != code[:-1], out=rank[1:])
    choice = np.empty((len(sizes), len(code)), dtype=np.int64)
    rest = code
    for j in range(len(sizes) - 1, -1, -1):
        choice[j], rest = rest % sizes[j], rest // sizes[j]
    return state, choice, rank


def gather_slots(cmds: list[Command], choice: np.ndarray, state: np.ndarray, per_cmd: dict,
                 record: list | None, whole: bool) -> Slots:
    """One module's slots on the pairs: each pair's command's distribution at its state
    (padded with zero-probability slots to the module's most branches). ``whole``: the
    pairs of a command are all its states (the module synchronises with no other)."""
    used = distinct(choice)
    K = max(per_cmd[id(cmds[k])][2].P.shape[0] for k in used.tolist())
    n = len(state)
    if len(used) == 1:
        _, gidx, slots = per_cmd[id(cmds[int(used[0])])]
        if record is not None:
            record.append((cmds[int(used[0])], None, state, None))
        same = whole or np.array_equal(gidx, state)  # the pairs: the command's states
        return slots if same else slots.take(np.searchsorted(gidx, state))
    P = np.zeros((K, n))
    D = np.zeros((K, n), dtype=np.int64)
    E = np.zeros((K, n), dtype=bool)
    if whole:  # the pairs come command by command already
        order = np.arange(n)
        bounds = np.searchsorted(choice, np.append(used, used[-1] + 1))
    else:
        order = np.argsort(choice, kind="stable")
        bounds = np.searchsorted(choice[order], np.append(used, used[-1] + 1))
    for i, k in enumerate(used.tolist()):
        sel = order[bounds[i]:bounds[i + 1]]
        _, gidx, slots = per_cmd[id(cmds[k])]
        if record is not None:
            record.append((cmds[k], None, state[sel], None))
        kc = slots.P.shape[0]
        if whole:
            P[:kc, sel], D[:kc, sel], E[:kc, sel] = slots.P, slots.D, slots.E
            continue
        pos = np.searchsorted(gidx, state[sel])
        P[:kc, sel], D[:kc, sel], E[:kc, sel] = (slots.P[:, pos], slots.D[:, pos],
                                                 slots.E[:, pos])
    return Slots(P, D, E)


def _entry_order(st: np.ndarray, grp: np.ndarray, succ: np.ndarray, n_groups: int,
                 space: int) -> np.ndarray:
    """``np.lexsort((succ, grp, st))``: one stable sort of a combined key where it fits in
    an int64 (several times faster than three sorts)."""
    n = int(st.max()) + 1 if len(st) else 0
    if n * n_groups * (space + 1) >= 1 << 62:
        return np.lexsort((succ, grp, st))
    key = st * n_groups
    key += grp
    key *= space + 1
    key += succ
    key += 1
    return np.argsort(key, kind="stable")


def merged_rows(parts: list[list[np.ndarray]], group_action: list[int], space: int
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(row_state, row_action, indptr, succ, prob)`` of a block's transition entries
    ``parts`` (state, group, successor, probability): sorted by (state, group, successor),
    equal entries merged (probabilities summed in that order), one row per (state, group)."""
    st_parts, grp_parts, succ_parts, prob_parts = parts
    if not st_parts:
        st = grp = succ = np.empty(0, dtype=np.int64)
        prob = np.empty(0)
    else:
        st, grp = np.concatenate(st_parts), np.concatenate(grp_parts)
        succ, prob = np.concatenate(succ_parts), np.concatenate(prob_parts)
    order = _entry_order(st, grp, succ, len(group_action), space)
    st, grp, succ, prob = st[order], grp[order], succ[order], prob[order]
    if len(st):
        new = np.ones(len(st), dtype=bool)
        new[1:] = (st[1:] != st[:-1]) | (grp[1:] != grp[:-1]) | (succ[1:] != succ[:-1])
        starts = np.flatnonzero(new)
        prob = np.add.reduceat(prob, starts)
        st, grp, succ = st[starts], grp[starts], succ[starts]
        row_new = np.ones(len(st), dtype=bool)
        row_new[1:] = (st[1:] != st[:-1]) | (grp[1:] != grp[:-1])
        row_starts = np.flatnonzero(row_new)
    else:
        row_starts = np.empty(0, dtype=np.int64)
    row_state = st[row_starts]
    row_action = (
        np.asarray(group_action, dtype=np.int32)[grp[row_starts]]
        if len(row_starts)
        else np.empty(0, dtype=np.int32)
    )
    indptr = np.append(row_starts, len(st)).astype(np.int64)
    return row_state, row_action, indptr, succ, prob
