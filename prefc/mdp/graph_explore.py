"""The graph explorer: the reachable part of a :class:`SymbolicModel`, blocks of any shape.

States are expanded (:class:`~prefc.mdp.expand.Expander`) a whole frontier at a time, and
while frontiers stay tiny and steady (a deep model such as a long counter; a speculation
costs a renumbering of all the states at the end, which a large model waits for) with states
predicted from the recent code deltas, speculatively: a speculative state counts only once a
reached state leads to it (one BFS per round in scipy). A small valuation space is expanded
whole, as one speculative round, once the batches so far have cost about as much.
Afterwards one breadth-first search over the discovered graph numbers the reachable states
exactly as the level explorer of :mod:`prefc.mdp.explore` does, so the cost per state and
per transition is the same on deep and on wide models. Whatever would make the output depend
on the blocks (a diagnostic, more than ``max_states`` states, a probability with too many
values) raises :class:`Fallback`, except that more than ``max_states`` states with no
diagnostic met is :class:`TooManyStates` (the level explorer would report that too, after
exploring them all again, one BFS level at a time; the count it stopped at is the graph
explorer's own).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from fractions import Fraction

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import breadth_first_order

from prefc.base import progress
from prefc.mdp import codes as state_codes
from prefc.mdp.codes import CodeIndex, distinct, level_order, owners, ranges
from prefc.mdp.expand import EXACT_VALUES_LIMIT, Expander
from prefc.spec.model import SymbolicModel
from prefc.spec.values import EvalError

SPEC_FRONTIER = 256  # speculate while the frontier has fewer states than this
SPEC_START, SPEC_MIN = 256, 64  # speculative states per round (adapted to the hit rate)
SPEC_DELTAS = 4  # the most frequent code deltas used to predict states
SPEC_LEVELS = 64  # prediction depth with more than one delta
SPEC_ROUNDS = 4  # speculative rounds kept waiting to be reached
SPEC_AFTER = 16  # narrow batches in a row before speculating
SPEC_GROWTH = 2  # nor while the frontier grew or shrank more than this over those batches
SPEC_RENUMBER = 8192  # a first speculation waits a batch per this many states (renumbered)
# speculating costs expansions that mostly miss and a BFS over each round; it pays where a
# block costs much whatever its size: where the last one evaluated at least this many
# guards or commands from their expressions (not from tables), or while most predicted
# states are reached (a deep chain); otherwise it is tried again every SPEC_RETRY batches
SPEC_EVALUATED = 16
SPEC_RETRY = 64
# blocks grow past the chunk the expander's bound on a state's entries allows, to this many
# times fewer states than the entries per chunk over the most entries a state has had so far
# (the bound multiplies every module's commands and branches: often far above what happens)
BLOCK_MARGIN = 4
# a valuation space up to ``full_space`` states is expanded whole once it is at most this
# many states per batch expanded so far (a batch costs about as much as expanding that many
# states: expanding the space then costs at most what the batches so far did)
FULL_SPACE_BATCH = 512
FULL_SPACE_SPLIT = 4096  # a block of the whole space with a diagnostic is split to this size
BFS_ENTRIES_PER_LEVEL = 128  # the renumbering steps level by level if a bound on the levels
# leaves at least this many states and entries per level (else one search in scipy)


class Fallback(Exception):
    """The graph explorer cannot promise the level explorer's output: use the latter."""


class TooManyStates(Exception):
    """More than ``max_states`` states are reached (``reached`` so far), with no diagnostic
    on the way: E0508, without a second exploration by the level explorer."""

    def __init__(self, reached: int):
        super().__init__(reached)
        self.reached = reached


@dataclass
class Explored:
    """The reachable part, states in BFS order (``succ`` -1 for s⊥)."""

    codes: np.ndarray
    row_state: np.ndarray
    row_action: np.ndarray
    row_nnz: np.ndarray
    succ: np.ndarray
    prob: np.ndarray
    den: int  # common denominator of the probabilities (0: not exact)
    n_dead: int
    dead_codes: list[int]  # the first three deadlocks (codes)


def initial_code(model: SymbolicModel) -> int:
    return sum((v.init - v.lo) * v.mult for v in model.variables)


def state_space(model: SymbolicModel) -> int:
    v = model.variables
    return int(v[0].mult * v[0].radix) if v else 1


def graph_explorable(model: SymbolicModel) -> bool:
    """Whether the exactness of the probabilities is independent of the blocks: not when
    a command synchronised with another module's has a state-dependent probability (the
    level explorer counts its values wherever its block enables the combination)."""
    for ai in range(len(model.actions)):
        mods = [mod for mod in model.modules if ai in mod.sync]
        if len(mods) < 2:
            continue
        for mod in mods:
            for c in mod.sync[ai]:
                if any(b.prob is not None and not b.prob.is_const for b in c.branches):
                    return False
    return True


class _Exactness:
    """The common denominators of the probabilities, counted on the reachable states only
    (the level explorer's per-block accounting, made independent of the blocks)."""

    def __init__(self, ex: Expander):
        self.ex = ex
        self.const_used: dict[int, bool] = {}  # id(branch) -> used on a reachable state
        self.values: dict[int, dict[float, int]] = {}  # id(branch) -> value -> state id
        self.spec: dict[int, list[tuple[np.ndarray, np.ndarray | None]]] = {}
        self.branches: dict[int, tuple[int, object]] = {}  # id -> (module, branch)

    def commit(self, record: list, batch: np.ndarray, n_real: int) -> None:
        enabled: dict[int, list[np.ndarray]] = {}
        for cmd, br, rows, _ in record:
            if br is None:
                enabled.setdefault(id(cmd), []).append(rows)
        for cmd, br, rows, p in record:
            if br is None:
                continue
            key = id(br)
            self.branches[key] = (cmd.module, br)
            if p is None:  # a constant: counts where its command is used
                used = rows
                if cmd.action is not None:
                    used = np.concatenate(enabled.get(id(cmd), [np.empty(0, np.int64)]))
                real = used < n_real
                if real.any():
                    self.const_used[key] = True
                self.spec.setdefault(key, []).append((batch[used[~real]], None))
                continue
            real = rows < n_real
            seen = self.values.setdefault(key, {})
            if real.any():
                u, first = np.unique(p[real], return_index=True)
                ids = batch[rows[real][first]]
                for v, i in zip(u.tolist(), ids.tolist(), strict=True):
                    seen.setdefault(v, i)
                if len(seen) > EXACT_VALUES_LIMIT:
                    raise Fallback
            if not real.all():
                self.spec.setdefault(key, []).append((batch[rows[~real]], p[~real]))
        for cmd in {id(c): c for c, _, _, _ in record}.values():
            if id(cmd) not in self.ex.settled and all(
                    self.const_used.get(id(br)) for br in cmd.branches
                    if br.prob is not None and br.prob.is_const):
                self.ex.settled.add(id(cmd))

    def denominator(self, reached: np.ndarray, code: np.ndarray) -> int:
        dens = [1] * len(self.ex.m.modules)
        exact: list[tuple[int, Fraction]] = []
        for key, (mod, br) in self.branches.items():
            spec = self.spec.get(key, [])
            ids = np.concatenate([s[0] for s in spec]) if spec else np.empty(0, np.int64)
            hit = reached[ids]
            if br.prob.is_const:  # type: ignore[attr-defined]
                if self.const_used.get(key) or hit.any():
                    exact.append((mod, Fraction(br.prob.const)))  # type: ignore[attr-defined]
                continue
            seen = self.values.setdefault(key, {})
            if hit.any():
                vals = np.concatenate([s[1] for s in spec])[hit]  # type: ignore[misc]
                u, first = np.unique(vals, return_index=True)
                for v, i in zip(u.tolist(), ids[hit][first].tolist(), strict=True):
                    seen.setdefault(v, i)
            if len(seen) > EXACT_VALUES_LIMIT:
                raise Fallback
            for i in seen.values():
                row = self.ex.decode(code[[i]])[0]
                vals_ = {v.name: int(row[j]) for j, v in enumerate(self.ex.m.variables)}
                try:
                    exact.append((mod, Fraction(br.prob.exact(vals_))))  # type: ignore[attr-defined]
                except (EvalError, ValueError, ZeroDivisionError, OverflowError):
                    return 0
        for mod, value in exact:
            dens[mod] = math.lcm(dens[mod], value.denominator)
            if dens[mod] > 10**9:
                return 0
        return math.prod(dens)


@dataclass
class _Round:
    """Speculatively expanded states waiting to be reached: their graph among themselves
    (CSR, positions) and their edges leaving the round."""

    ids: np.ndarray
    sorted_ids: np.ndarray
    order: np.ndarray
    indptr: np.ndarray
    indices: np.ndarray
    out_pos: np.ndarray
    out_succ: np.ndarray

    def positions(self, ids: np.ndarray) -> np.ndarray:
        return self.order[np.searchsorted(self.sorted_ids, ids)]


class GraphExplorer:
    """Discovers the reachable graph; :meth:`run` numbers it in BFS order."""

    def __init__(self, model: SymbolicModel, ex: Expander, max_states: int, chunk: int,
                 dense_limit: int, chunk_entries: int = 0, full_space: int = 0):
        self.m, self.ex, self.max_states = model, ex, max_states
        self.full_space = full_space  # valuation spaces up to this size are expanded whole
        self.space = state_space(model)
        self.chunk, self.chunk_entries = chunk, chunk_entries
        self.index = CodeIndex(self.space, dense_limit)
        cap = 1024
        self.code = np.zeros(cap, dtype=np.int64)
        self.reached = np.zeros(cap, dtype=bool)
        self.expanded = np.zeros(cap, dtype=bool)
        self.row0 = np.zeros(cap, dtype=np.int64)
        self.nrows = np.zeros(cap, dtype=np.int64)
        self.round_of = np.full(cap, -1, dtype=np.int64)
        self.mark = np.zeros(cap, dtype=np.int64)  # scratch for deduplicating ids
        self.n_ids = self.n_reached = self.n_rows = 0
        self.store: list[list[np.ndarray]] = [[], [], [], []]  # action, nnz, succ, prob
        self.dead: list[np.ndarray] = []
        self.frontier: deque[np.ndarray] = deque()
        self.exactness = _Exactness(ex)
        self.rounds: dict[int, _Round] = {}
        self.n_rounds = 0
        self.n_batches = 0  # batches of reached states expanded
        self.n_speculative = 0  # states expanded ahead of being reached (a bound)
        self.budget = SPEC_START
        self.deltas = np.empty(0, dtype=np.int64)
        self.last_spec: np.ndarray | None = None
        self.spec_failures = 0
        self.narrow = 0  # consecutive batches with a narrow frontier
        self.widths: deque[int] = deque(maxlen=SPEC_AFTER + 1)  # the last frontiers' sizes
        self.slow = 0  # guards and commands the last batch evaluated from expressions
        self.hits_ok = True  # most states of the last speculation were reached
        self.peak = 1  # the most transition entries of one state so far
        # whether ids were ever given out ahead of BFS (a speculation, even one abandoned
        # for a diagnostic in a speculative state): then the ids are not the BFS numbering
        self.speculated = False

    def ids(self, codes: np.ndarray) -> np.ndarray:
        """The ids of ``codes``; new codes get the next ids."""
        ids = self.index.lookup(codes)
        new = ids < 0
        if new.any():  # numbered in the order of their first occurrence
            u, first, inverse = state_codes.first_seen(codes[new])
            order = np.argsort(first, kind="stable")
            rank = np.empty(len(u), dtype=np.int64)
            rank[order] = np.arange(len(u))
            n0 = self.n_ids
            self._grow(n0 + len(u))
            fresh = np.arange(n0, n0 + len(u), dtype=np.int64)
            self.code[fresh] = u[order]
            ends = self.index.ends[new][first[order]] if self.index.dense is None else None
            self.index.add(u[order], fresh, ends)
            self.n_ids += len(u)
            ids[new] = n0 + rank[inverse.reshape(-1)]
        return ids

    def _grow(self, n: int) -> None:
        if n <= (cap := len(self.code)):
            return
        new = max(n, 2 * cap)
        for name in ("code", "reached", "expanded", "row0", "nrows", "round_of", "mark"):
            old = getattr(self, name)
            arr = np.full(new, -1 if name == "round_of" else 0, dtype=old.dtype)
            arr[:cap] = old
            setattr(self, name, arr)

    def _pop(self, limit: int) -> np.ndarray:
        out, n = [], 0
        while self.frontier and n < limit:
            a = self.frontier.popleft()
            if n + len(a) > limit:
                self.frontier.appendleft(a[limit - n :])
                a = a[: limit - n]
            out.append(a)
            n += len(a)
        return np.concatenate(out)

    def run(self) -> Explored:
        self.ids(np.array([initial_code(self.m)], dtype=np.int64))
        self._reach(np.array([0], dtype=np.int64))
        n_batches = 0
        while self.frontier:
            progress.report("exploring the MDP", states=self.n_reached)
            n_batches += 1
            if self.space <= min(self.full_space, n_batches * FULL_SPACE_BATCH):
                self.full_space = 0  # once
                self._switch_to_space()
                continue
            real = self._pop(self._block())
            self.narrow = self.narrow + 1 if len(real) < SPEC_FRONTIER else 0
            self.widths.append(len(real))
            low, high = sorted((len(real), self.widths[0]))
            worth = (self.slow >= SPEC_EVALUATED or self.hits_ok
                     or self.narrow % SPEC_RETRY == 0) and SPEC_GROWTH * low >= high
            wait = SPEC_AFTER + (0 if self.speculated else self.n_reached // SPEC_RENUMBER)
            spec = self._speculate(real) if self.narrow > wait and worth else None
            self._expand(real, spec)
        return self._finish()

    def _expand(self, real: np.ndarray, spec: np.ndarray | None) -> None:
        batch = real if spec is None or not len(spec) else np.concatenate([real, spec])
        self.n_batches += 1
        self.n_speculative += len(batch) - len(real)
        ex = self.ex
        ex.record = record = []
        evaluated = ex.evaluated
        out = ex.expand(self.code[batch])
        self.slow = ex.evaluated - evaluated
        if ex.found:  # a diagnostic: among the real states, the level explorer reports it
            ex.found = False
            if len(batch) == len(real):
                raise Fallback
            self.spec_failures += 1
            self.budget = max(SPEC_MIN, self.budget // 2)
            if self.spec_failures >= 3:
                self.deltas = np.empty(0, dtype=np.int64)  # no more speculation
            self._expand(real, None)
            return
        n_real = len(real)
        ent_state, succ, live = self._store(batch, out, record, n_real)
        if n_real < SPEC_FRONTIER:
            sample = np.flatnonzero(live)[:4096]
            d = out[3][sample] - self.code[batch[ent_state[sample]]]
            d = d[d != 0]
            if len(d) and self.spec_failures < 3:
                u, c = np.unique(d, return_counts=True)
                self.deltas = u[np.argsort(-c, kind="stable")[:SPEC_DELTAS]]
        if len(batch) > n_real:
            self._add_round(batch[n_real:], ent_state - n_real, succ)
        self._reach(succ[live & (ent_state < n_real)])

    def _store(self, batch: np.ndarray, out: tuple, record: list, n_real: int
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Keep the expansion ``out`` of ``batch`` (its first ``n_real`` states reached);
        returns each entry's state (position in ``batch``), successor id and liveness."""
        row_state, row_action, indptr, succ_codes, prob, dead = out
        self.exactness.commit(record, batch, n_real)
        nnz = np.diff(indptr)
        live = succ_codes >= 0
        succ = np.full(len(succ_codes), -1, dtype=np.int64)
        succ[live] = self.ids(succ_codes[live])
        counts = np.bincount(row_state, minlength=len(batch))
        self.row0[batch] = self.n_rows + np.cumsum(counts) - counts
        self.nrows[batch] = counts
        self.expanded[batch] = True
        self.n_rows += len(row_action)
        for lst, a in zip(self.store, (row_action, nnz, succ, prob), strict=True):
            lst.append(a)
        if dead.any():
            self.dead.append(batch[dead])
        ent_state = row_state[owners(nnz)]
        if len(ent_state):
            self.peak = max(self.peak, int(np.bincount(ent_state).max()))
        return ent_state, succ, live

    def _block(self) -> int:
        return max(self.chunk, self.chunk_entries // (BLOCK_MARGIN * self.peak))

    # -- full-space expansion
    def _switch_to_space(self) -> None:
        """Expand all the rest of the valuation space and reach through it from the
        frontier: the states left unexpanded (a diagnostic) stay in the frontier."""
        waiting = np.concatenate(self.frontier)
        self.frontier.clear()
        self._expand_space()
        exp = self.expanded[waiting]
        if (~exp).any():
            self.frontier.append(waiting[~exp])
        self._reach(self._cascade(waiting[exp]))
        if self.n_reached > self.max_states:
            raise TooManyStates(self.n_reached)

    def _expand_space(self) -> None:
        """Expand every valuation not expanded yet, as one speculative round (a deep model
        then costs no expansion per BFS level). A block meeting a diagnostic is split in
        halves down to FULL_SPACE_SPLIT states and then left unexpanded: its states are
        expanded as real ones if they are reached, so that only reachable problems count."""
        self.ids(np.arange(self.space, dtype=np.int64))
        self.speculated = True
        step = FULL_SPACE_SPLIT
        todo = np.flatnonzero(~self.expanded[: self.n_ids])
        fresh = [todo[lo : lo + step] for lo in range(0, len(todo), step)][::-1]
        split: list[np.ndarray] = []  # halves of blocks that met a diagnostic: not merged
        kept: list[np.ndarray] = []
        src: list[np.ndarray] = []
        dst: list[np.ndarray] = []
        n_kept = 0
        while split or fresh:
            if split:
                block = split.pop()
            else:
                block = fresh.pop()
                while fresh and len(block) + len(fresh[-1]) <= self._block():
                    block = np.concatenate([block, fresh.pop()])
            self.ex.record = record = []
            out = self.ex.expand(self.code[block])
            self.n_speculative += len(block)
            if self.ex.found:
                self.ex.found = False
                if len(block) > step:
                    cut = (len(block) + 2 * step - 1) // (2 * step) * step
                    split.extend([block[cut:], block[:cut]])
                continue
            ent_state, succ, _ = self._store(block, out, record, 0)
            kept.append(block)
            src.append(ent_state + n_kept)
            dst.append(succ)
            n_kept += len(block)
        if kept:
            self._add_round(np.concatenate(kept), np.concatenate(src), np.concatenate(dst))

    # -- speculation
    def _speculate(self, real: np.ndarray) -> np.ndarray | None:
        if not len(self.deltas) or not len(real):
            return None
        if self.last_spec is not None and len(self.last_spec):
            hit = float(self.reached[self.last_spec].mean())
            self.hits_ok = hit >= 0.5
            if hit >= 0.5:
                self.budget = min(2 * self.budget, self.chunk)
            elif hit < 0.1:
                self.budget = max(self.budget // 2, SPEC_MIN)
        base, d = self.code[real], self.deltas
        if len(d) == 1:
            steps = np.arange(1, max(1, self.budget // len(base)) + 1, dtype=np.int64)
            cand = (base[:, None] + d[0] * steps[None, :]).ravel()
        else:
            parts, cur, total = [], base, 0
            for _ in range(SPEC_LEVELS):
                cur = distinct((cur[:, None] + d[None, :]).ravel())
                cur = cur[(cur >= 0) & (cur < self.space)]
                parts.append(cur)
                total += len(cur)
                if total >= self.budget or not len(cur):
                    break
            cand = np.concatenate(parts)[: 2 * self.budget]
        cand = distinct(cand[(cand >= 0) & (cand < self.space)])
        known = self.index.lookup(cand)
        k = known[known >= 0]
        fresh = np.ones(len(cand), dtype=bool)
        fresh[known >= 0] = ~self.reached[k] & ~self.expanded[k]
        self.last_spec = self.ids(cand[fresh])
        self.speculated |= bool(len(self.last_spec))
        return self.last_spec

    def _add_round(self, ids: np.ndarray, src_pos: np.ndarray, succ: np.ndarray) -> None:
        sel = (src_pos >= 0) & (succ >= 0)
        src, dst = src_pos[sel], succ[sel]
        order = np.argsort(ids, kind="stable")
        sorted_ids = ids[order]
        m = len(ids)
        p = np.minimum(np.searchsorted(sorted_ids, dst), m - 1)
        inside = sorted_ids[p] == dst
        g = sp.csr_matrix((np.ones(int(inside.sum()), dtype=np.int8),
                           (src[inside], order[p[inside]])), shape=(m, m))
        key, self.n_rounds = self.n_rounds, self.n_rounds + 1
        self.rounds[key] = _Round(ids, sorted_ids, order, g.indptr.astype(np.int64),
                                  g.indices.astype(np.int64), src[~inside], dst[~inside])
        self.round_of[ids] = key
        if len(self.rounds) > SPEC_ROUNDS:  # forget the oldest round's unreached states
            old = self.rounds.pop(min(self.rounds))
            lost = old.ids[~self.reached[old.ids]]
            self.expanded[lost] = False
            self.round_of[old.ids] = -1

    def _reach(self, ids: np.ndarray) -> None:
        """Mark ``ids`` and everything they reach through expanded states as reached; the
        unexpanded ones join the frontier."""
        while len(ids):
            ids = ids[~self.reached[ids]]
            if not len(ids):
                return
            pos = np.arange(len(ids))
            self.mark[ids] = pos
            ids = ids[self.mark[ids] == pos]  # one of each
            exp = self.expanded[ids]
            plain = np.sort(ids[~exp])  # ids in order of discovery (BFS order if no rounds)
            self.reached[plain] = True
            self.n_reached += len(plain)
            if len(plain):
                self.frontier.append(plain)
            ids = self._cascade(ids[exp])
            if self.n_reached > self.max_states:
                raise TooManyStates(self.n_reached)

    def _cascade(self, entry: np.ndarray) -> np.ndarray:
        """Reach speculative states from ``entry`` (one BFS in C per round); returns the
        successors leaving the rounds."""
        out = []
        rounds = self.round_of[entry]
        for key in distinct(rounds).tolist():
            rd = self.rounds[key]
            m = len(rd.ids)
            start = rd.positions(entry[rounds == key])
            indptr = np.append(rd.indptr, rd.indptr[-1] + len(start))
            g = sp.csr_matrix((np.ones(len(rd.indices) + len(start), dtype=np.int8),
                               np.concatenate([rd.indices, start]), indptr),
                              shape=(m + 1, m + 1))
            pos = breadth_first_order(g, m, directed=True, return_predecessors=False)[1:]
            ids = rd.ids[pos]
            new = ~self.reached[ids]
            pos, ids = pos[new], ids[new]
            self.reached[ids] = True
            self.n_reached += len(ids)
            mark = np.zeros(m, dtype=bool)
            mark[pos] = True
            out.append(rd.out_succ[mark[rd.out_pos]])
            if self.reached[rd.ids].all():
                del self.rounds[key]
                self.round_of[rd.ids] = -1
        return np.concatenate(out) if out else np.empty(0, dtype=np.int64)

    # -- canonical numbering
    def _finish(self) -> Explored:
        row_action, row_nnz, succ_all, prob_all = (np.concatenate(p) for p in self.store)
        row_ptr = state_codes.offsets(row_nnz)
        if not self.speculated:  # the ids are the BFS numbering already
            order = np.arange(self.n_ids, dtype=np.int64)
        else:
            order = self._bfs(row_ptr, succ_all)
        return self._renumber(order, row_action, row_nnz, row_ptr, succ_all, prob_all)

    def _bfs(self, row_ptr: np.ndarray, succ_all: np.ndarray) -> np.ndarray:
        """The reached states in BFS order from id 0, successors in row order."""
        n_ids = self.n_ids
        r0, nr = self.row0[:n_ids], self.nrows[:n_ids]
        # a batch adds at most one level, a speculative state at most one more: level by
        # level if that leaves the levels few for the states and entries (a wide graph),
        # else (a deep one) one search in scipy
        depth = self.n_batches + self.n_speculative
        if depth * BFS_ENTRIES_PER_LEVEL <= n_ids + len(succ_all):
            got = level_order(row_ptr[r0], row_ptr[r0 + nr], succ_all, depth + 1)
            if got is not None:
                return got
        st = np.flatnonzero(self.reached[:n_ids])
        r0, nr = r0[st], nr[st]
        e0, e1 = row_ptr[r0], row_ptr[r0 + nr]
        dst = succ_all[ranges(e0, e1 - e0)]
        owner = st[owners(e1 - e0)]
        keep = dst >= 0
        dst, owner = dst[keep], owner[keep]
        # scipy visits the neighbours of a node sorted by id. If every state lists its
        # successors in increasing id order already, that is the order wanted; else each
        # transition entry gets its own node between the two states, numbered in the order
        # the entries are met, so the states come out in the order of a BFS that visits
        # successors in row order
        n_e = len(dst)
        counts = np.bincount(owner, minlength=n_ids)
        same = owner[1:] == owner[:-1]
        if not (dst[1:][same] < dst[:-1][same]).any():
            indptr, indices, n = np.concatenate([[0], np.cumsum(counts)]), dst, n_ids
        else:
            indptr = np.concatenate([[0], np.cumsum(counts), n_e + np.arange(1, n_e + 1)])
            indices = np.concatenate([n_ids + np.arange(n_e), dst])
            n = n_ids + n_e
        idx = np.int32 if n < 2**31 - 1 and len(indices) < 2**31 - 1 else np.int64
        graph = sp.csr_matrix((np.ones(len(indices)), indices.astype(idx),
                               indptr.astype(idx)), shape=(n, n))
        order = breadth_first_order(graph, 0, directed=True, return_predecessors=False)
        return order[order < n_ids].astype(np.int64)

    def _renumber(self, order: np.ndarray, row_action: np.ndarray, row_nnz: np.ndarray,
                  row_ptr: np.ndarray, succ_all: np.ndarray, prob_all: np.ndarray) -> Explored:
        n_ids, n = self.n_ids, len(order)
        canon = np.full(n_ids, -1, dtype=np.int64)
        canon[order] = np.arange(n)
        r0, nr = self.row0[order], self.nrows[order]
        identity = (n == n_ids and len(row_action) == int(nr.sum())
                    and bool((order == np.arange(n)).all())
                    and bool((r0 == np.cumsum(nr) - nr).all()))
        if identity:  # ids, rows and entries are stored in the final order already
            row_action_, nnz, succ, prob = row_action, row_nnz, succ_all, prob_all
        else:
            rows = ranges(r0, nr)
            row_action_, nnz = row_action[rows], row_nnz[rows]
            succ, prob = state_codes.take_ranges([succ_all, prob_all], row_ptr[rows], nnz)
            state_codes.remap(succ, canon)
        dead = distinct(np.concatenate(self.dead)) if self.dead else np.empty(0, np.int64)
        dead = np.sort(canon[dead[self.reached[dead]]])
        codes = self.code[order]
        den = self.exactness.denominator(self.reached, self.code)
        return Explored(codes, owners(nr), row_action_, nnz, succ, prob, den, len(dead),
                         codes[dead[:3]].tolist())

