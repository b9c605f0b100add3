"""The reachable product of two guarded DFAs: the inner loop of every Boolean operation of
the compositional translation, written for two (the general ``product_reach_symbolic`` of
``prefc.logic.symbolic`` serves more).

Product states are numbered as found, their pairs encoded as one int; over disjoint atoms a
conjunction of two non-false guards is never false and its least letter is the union of
theirs, so the canonical sort keys of the product's edges come with them, without a walk
over the conjoined BDDs.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from prefc.logic.budget import current_limits
from prefc.logic.guards import Guard, GuardSpace

Key = tuple[int, int]  # GuardSpace.letter_key of a guard


def pair_product(
    a_edges: Sequence[Sequence[tuple[int, Guard]]], a_initial: int,
    b_edges: Sequence[Sequence[tuple[int, Guard]]], b_initial: int,
    stop_a: frozenset[int], stop_b: frozenset[int], space: GuardSpace, disjoint: bool,
    with_keys: bool,
) -> tuple[np.ndarray, list[tuple[tuple[int, Guard], ...]], list[list[Key]] | None]:
    """Component states per product state (0 initial), the guarded edges, and with
    ``with_keys`` (atoms ``disjoint``) the letter key of every edge. ``stop_a``/``stop_b``:
    the states that decide the product (see ``product_reach_symbolic``): all pairs with one
    of them are one state, the sink."""
    false = space.false
    nb = len(b_edges)
    keys_a = keys_b = None
    if with_keys:
        keys_a = [[space.letter_key(g) for _, g in e] for e in a_edges]
        keys_b = [[space.letter_key(g) for _, g in e] for e in b_edges]
    index = {a_initial * nb + b_initial: 0}
    comps = [(a_initial, b_initial)]
    out: list[tuple[tuple[int, Guard], ...]] = []
    out_keys: list[list[Key]] | None = [] if with_keys else None
    sink = -1
    limits = current_limits()
    n_edges = 0
    head = 0
    while head < len(comps):
        limits.check(len(comps), n_edges)
        qa, qb = comps[head]
        head += 1
        if head - 1 == sink:
            out.append(((sink, space.true),))
            if out_keys is not None:
                out_keys.append([(0, 0)])
            n_edges += 1  # the sink's loop
            continue
        row: list[tuple[int, Guard]] = []
        row_keys: list[Key] = []
        to_sink = false
        sink_key: Key | None = None
        eb = b_edges[qb]
        kb_row = keys_b[qb] if keys_b is not None else None
        for i, (ta, g) in enumerate(a_edges[qa]):
            ka = keys_a[qa][i] if keys_a is not None else None
            if ta in stop_a:
                to_sink = to_sink | g
                if ka is not None and (sink_key is None or ka < sink_key):
                    sink_key = ka
                continue
            base = ta * nb
            for j, (tb, h) in enumerate(eb):
                gh = g & h
                if not disjoint and gh == false:
                    continue
                key = None
                if ka is not None and kb_row is not None:
                    kb = kb_row[j]
                    key = (ka[0] + kb[0], ka[1] + kb[1])
                if tb in stop_b:
                    to_sink = to_sink | gh
                    if key is not None and (sink_key is None or key < sink_key):
                        sink_key = key
                    continue
                code = base + tb
                got = index.get(code)
                if got is None:
                    got = index[code] = len(comps)
                    comps.append((ta, tb))
                row.append((got, gh))
                if key is not None:
                    row_keys.append(key)
        if to_sink != false:
            if sink < 0:
                sink = len(comps)
                comps.append((min(stop_a), b_initial) if stop_a else (a_initial, min(stop_b)))
            row.append((sink, to_sink))
            if sink_key is not None:
                row_keys.append(sink_key)
        out.append(tuple(row))
        n_edges += len(row)
        if out_keys is not None:
            out_keys.append(row_keys)
    limits.check(len(comps), n_edges)
    return np.asarray(comps, dtype=np.int64).reshape(len(comps), 2), out, out_keys
