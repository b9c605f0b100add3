"""Exploring a :class:`SymbolicModel` into an :class:`ExplicitMDP` (DESIGN.md §2, §3).

The reachable states are numbered in breadth-first order from the initial valuation — the
successors of a state in the order of its rows (action, then command combination) and within
a row by state code — and s⊥ comes last. Blocks of states are expanded by
:class:`~prefc.mdp.expand.Expander`; two drivers give the same MDP:

* the *graph explorer* (the default, :mod:`prefc.mdp.graph_explore`) expands states in
  blocks of any shape, speculatively too, and numbers the reachable part afterwards with one
  breadth-first search: its cost per state and per transition is the same deep or wide;
* the *level explorer* expands one BFS level at a time, in chunks. Its diagnostics name the
  first state of the first block where something goes wrong, so whenever the graph explorer
  meets a diagnostic (or more than ``max_states`` states, or a probability whose exactness
  depends on the blocks) exploration starts again with the level explorer, which reports
  exactly as before.
"""

from __future__ import annotations

import math
from functools import partial

import numpy as np
import scipy.sparse as sp

from prefc.base import progress
from prefc.base.diagnostics import Diagnostic, PrefcError, Reporter
from prefc.mdp.codes import CodeIndex, decode_codes, offsets
from prefc.mdp.expand import Expander
from prefc.mdp.explicit import ExplicitMDP, exact_texts, letters_from_truth
from prefc.mdp.graph_explore import (
    Explored,
    Fallback,
    GraphExplorer,
    TooManyStates,
    graph_explorable,
    initial_code,
    state_space,
)
from prefc.spec.model import SymbolicModel

DENSE_INDEX_LIMIT = 1 << 24  # valuation spaces up to this size use a dense code -> id table
ENTRIES_PER_CHUNK = 4_000_000
FULL_SPACE_LIMIT = 1 << 20  # valuation spaces up to this size are expanded whole, at once


class _Found(Exception):
    """Diagnostics found while exploring; exploration stops."""


def too_many_states(model: SymbolicModel, max_states: int, reached: int) -> Diagnostic:
    """E0508: exploration stopped past ``max_states``, naming the widest variables."""
    return Diagnostic.error(
        "E0508",
        f"the MDP has more than {max_states:,} reachable states (stopped exploring at "
        f"{reached:,}); the widest ranges: {model.widest_variables()}",
        model.anchor,
        help="raise --max-states N, or shrink the variables' ranges",
    )


def _chunk(ex: Expander) -> int:
    return max(64, ENTRIES_PER_CHUNK // max(ex.fan, 1))


# -- the level explorer (the reference) ------------------------------------------------------


def _explore_levels(model: SymbolicModel, ex: Expander, max_states: int) -> Explored:
    """Level by level in chunks; raises _Found at the first chunk with diagnostics."""
    init = np.array([initial_code(model)], dtype=np.int64)
    index = CodeIndex(state_space(model), DENSE_INDEX_LIMIT)
    index.add(init, np.array([0]))
    chunk = _chunk(ex)
    n_known, frontier, all_codes = 1, init, [init]
    parts: list[list[np.ndarray]] = [[], [], [], [], []]
    n_dead, dead_codes = 0, []
    offset = 0  # id of frontier[0]
    while len(frontier):
        progress.report("exploring the MDP", states=n_known)
        next_parts = []
        for lo in range(0, len(frontier), chunk):
            codes = frontier[lo : lo + chunk]
            row_state, row_action, indptr, succ, prob, dead = ex.expand(codes)
            if ex.found:
                raise _Found
            if dead.any():
                n_dead += int(dead.sum())
                dead_codes.extend(codes[dead][: max(0, 3 - len(dead_codes))].tolist())
            ids = np.full(len(succ), -1, dtype=np.int64)
            live = succ >= 0
            ids_live = index.lookup(succ[live])
            unknown = ids_live < 0
            if unknown.any():
                u, first = np.unique(succ[live][unknown], return_index=True)
                new_codes = u[np.argsort(first, kind="stable")]
                index.add(new_codes, np.arange(n_known, n_known + len(new_codes)))
                n_known += len(new_codes)
                if n_known > max_states:
                    ex.reporter.add(too_many_states(model, max_states, n_known))
                    raise _Found
                next_parts.append(new_codes)
                all_codes.append(new_codes)
                ids_live = index.lookup(succ[live])
            ids[live] = ids_live
            for lst, a in zip(parts, (row_state + offset + lo, row_action, np.diff(indptr),
                                      ids, prob), strict=True):
                lst.append(a)
        offset += len(frontier)
        frontier = np.concatenate(next_parts) if next_parts else np.empty(0, np.int64)
    row_state, row_action, row_nnz, succ, prob = (np.concatenate(p) for p in parts)
    return Explored(np.concatenate(all_codes), row_state, row_action, row_nnz, succ, prob,
                     math.prod(ex.dens) if ex.exact_ok else 0, n_dead, dead_codes)


# -- assembling the MDP -----------------------------------------------------------------------


EXACT_CHUNK = 1 << 20  # probabilities snapped this many at a time (no full-size temporaries)


def _numerators(prob: np.ndarray, den: int) -> np.ndarray | None:
    """The probabilities as multiples of 1/den (floats holding integers), or None if den is
    not known or some probability is not within 1e-3/den of such a multiple."""
    if den <= 0 or den > 10**12 or not len(prob):
        return None
    out = np.empty(len(prob))
    for lo in range(0, len(prob), EXACT_CHUNK):
        scaled = prob[lo : lo + EXACT_CHUNK] * den
        num = np.rint(scaled)
        if np.abs(scaled - num).max() > 1e-3:
            return None
        out[lo : lo + EXACT_CHUNK] = num
    return out


def _assemble(model: SymbolicModel, ex: Expander, res: Explored) -> ExplicitMDP:
    n_known = len(res.codes)
    n = n_known + 1
    terminal = n_known
    succ = res.succ
    succ[succ < 0] = terminal
    indptr = offsets(res.row_nnz)
    data = _numerators(res.prob, res.den)
    shape = (len(res.row_state), n)
    num, den = None, 0
    if data is not None:  # sort columns with the exact numerators (< 2^53) as the data
        mat = sp.csr_matrix((data, succ, indptr), shape=shape)
        mat.sort_indices()
        num, den = mat.data.astype(np.int64), res.den
        np.divide(mat.data, den, out=mat.data)
    else:
        mat = sp.csr_matrix((res.prob, succ, indptr), shape=shape)
        mat.sort_indices()
    counts = np.bincount(res.row_state, minlength=n)
    row_starts = offsets(counts)
    atoms = tuple(model.props)
    env = ex.env(res.codes)  # the columns the props read, decoded as they are read
    truth = np.zeros((n, len(atoms)), dtype=bool)
    for i, a in enumerate(atoms):
        c = model.props[a]
        if c is not None and c.type != "error":
            truth[:n_known, i] = ex.eval(c, env)[0]
    letters, alphabet = letters_from_truth(truth, atoms, terminal)
    return ExplicitMDP(
        transitions=mat,
        row_starts=row_starts,
        choice_actions=res.row_action.astype(np.int32, copy=False),
        action_names=tuple(model.actions),
        initial=0,
        terminal=terminal,
        letters=letters,
        alphabet=alphabet,
        atoms=atoms,
        variables=tuple(v.name for v in model.variables),
        valuations=partial(decode_codes, res.codes, ex.lo, ex.radix, 1),  # when read
        origin=model.block.span,
        exact_probabilities=exact_texts(num, den),
        variable_types=tuple(v.type for v in model.variables),
        probability_numerators=num,
        probability_denominator=den,
    )


def explore(model: SymbolicModel, max_states: int, *, levels: bool = False,
            notes: list[Diagnostic] | None = None) -> ExplicitMDP:
    """The reachable part of a (modules-form) model; raises PrefcError with the located
    diagnostics of exploration (deadlocks, evaluation errors, too many states, ...).
    ``levels`` forces the level explorer (the reference the graph explorer must match).
    A PRISM model's deadlock states get a self-loop and a note, appended to ``notes``."""
    res = None
    if not levels and graph_explorable(model):
        try:
            ex0 = Expander(model, Reporter())
            res = GraphExplorer(model, ex0, max_states, _chunk(ex0), DENSE_INDEX_LIMIT,
                                ENTRIES_PER_CHUNK, FULL_SPACE_LIMIT).run()
        except Fallback:
            res = None
        except TooManyStates as exc:
            raise PrefcError([too_many_states(model, max_states, exc.reached)]) from None
    reporter = Reporter()
    ex = Expander(model, reporter)
    if res is None:
        try:
            res = _explore_levels(model, ex, max_states)
        except _Found:
            reporter.raise_if_errors()
            raise
    if res.n_dead and model.deadlock_action is not None:
        shown = ", ".join(
            ex.describe(ex.env(np.array(res.dead_codes)), j) for j in range(len(res.dead_codes))
        )
        if notes is not None:
            notes.append(Diagnostic.note(
                "N0501", f"{res.n_dead} reachable state(s) have no enabled command and get a "
                f"self-loop, as in PRISM and Storm, e.g. {shown}", model.anchor))
    elif res.n_dead:
        shown = ", ".join(
            ex.describe(ex.env(np.array(res.dead_codes)), j) for j in range(len(res.dead_codes))
        )
        reporter.error(
            "E0506",
            f"{res.n_dead} reachable state(s) have no enabled action, e.g. {shown}",
            model.anchor,
            help="add a command that is enabled there (e.g. `[stop] true -> end;`) or "
            "a `terminate when` condition covering them",
        )
        reporter.raise_if_errors()
    mdp = _assemble(model, ex, res)
    reporter.raise_if_errors()  # evaluation errors in props
    return mdp
