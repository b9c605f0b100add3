"""The graph explorer (blocks of any shape, speculation, BFS renumbering afterwards) gives
exactly the level explorer's MDP and diagnostics: numbering, rows, probabilities, exact
numerators, letters — on deep, wide, modular and random models."""

from __future__ import annotations

import dataclasses
import re
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings

import prefc.mdp.build as build_module
import prefc.mdp.codes as codes_module
import prefc.mdp.combine as combine_module
import prefc.mdp.expand as expand_module
import prefc.mdp.explore as explore_module
import prefc.mdp.graph_explore as graph_module
import prefc.mdp.tables as tables_module
from prefc.base.diagnostics import PrefcError
from prefc.compiler import Options, compile_file
from prefc.mdp.explicit import ExplicitMDP, exact_texts

from .mdp_util import build
from .test_mdp_modules_hypothesis import models, to_text

GARDEN = (Path(__file__).resolve().parent.parent / "examples" / "garden.pref").read_text()

DEEP = """const int N = 3000;
mdp { module m { x : [0..N] init 0; [a] x < N -> (x'=x+1); [b] true -> end; } }"""
WIDE = """const int N = 3000;
mdp { module m { x : [0..N] init 0;
  [a] 2*x+2 <= N -> 0.5:(x'=2*x+1) + 0.5:(x'=2*x+2); [b] true -> end; } }"""
# two deltas, a random walk on a strip, a clock: deep and a little wide
WALK = """mdp {
  module clock { t : [0..400] init 0; [] t < 400 -> (t'=t+1); }
  module walker { x : [0..5] init 0;
    [go] t < 400 -> 1/3:(x'=min(x+1,5)) + 2/3:(x'=max(x-1,0));
    [rest] t < 400 -> true;
    [stop] true -> end; }
}"""
# synchronised modules, nondeterministic combinations, a terminate condition, and a
# probability with many values along a chain
SYNC = """mdp {
  module a { x : [0..300] init 0;
    [go] x < 300 -> 1/2:(x'=x+1) + 1/2:(x'=min(x+2,300));
    [go] x < 300 -> (x'=x+1);
    [stop] true -> end; }
  module b { y : [0..1] init 0; [go] true -> (y'=1-y); [stop] true -> true; }
  terminate when x = 300;
}"""
VALUES = """mdp { module m { x : [0..600] init 0;
  [a] x < 600 -> (x+1)/601:(x'=x+1) + (600-x)/601:(x'=min(x+2, 600));
  [b] true -> end; } }"""


def levels(model, max_states):
    return ORIGINAL(model, max_states, levels=True)


ORIGINAL = explore_module.explore


def both(text: str, monkeypatch, **overrides) -> tuple[ExplicitMDP, ExplicitMDP]:
    graph = build(text, overrides=overrides, check_termination=False)
    with monkeypatch.context() as m:
        m.setattr(build_module, "explore", levels)
        ref = build(text, overrides=overrides, check_termination=False)
    return graph, ref


def assert_same(a: ExplicitMDP, b: ExplicitMDP) -> None:
    assert a.n_states == b.n_states
    assert (a.valuations == b.valuations).all()
    assert (a.row_starts == b.row_starts).all()
    assert (a.choice_actions == b.choice_actions).all()
    for x, y in ((a.transitions, b.transitions),):
        assert (x.indptr == y.indptr).all() and (x.indices == y.indices).all()
        assert (x.data == y.data).all()
    assert a.probability_denominator == b.probability_denominator
    if b.probability_numerators is None:
        assert a.probability_numerators is None
    else:
        assert (a.probability_numerators == b.probability_numerators).all()
    assert a.exact_probabilities == b.exact_probabilities
    assert (a.letters == b.letters).all() and a.alphabet == b.alphabet


@pytest.fixture(params=["default", "speculate-early", "sparse-small-chunks", "tables-at-once"])
def settings_(request, monkeypatch):
    """Speculation from the first batch on, the sorted index with tiny chunks, and every
    command tabulated from its first block on."""
    if request.param == "tables-at-once":
        monkeypatch.setattr(tables_module, "TABLE_AFTER", 0)
    if request.param == "speculate-early":
        monkeypatch.setattr(graph_module, "SPEC_AFTER", 0)
        monkeypatch.setattr(graph_module, "SPEC_START", 8)
        monkeypatch.setattr(graph_module, "SPEC_MIN", 2)
    if request.param == "sparse-small-chunks":
        monkeypatch.setattr(explore_module, "DENSE_INDEX_LIMIT", 0)
        monkeypatch.setattr(explore_module, "ENTRIES_PER_CHUNK", 1)
        monkeypatch.setattr(graph_module, "SPEC_AFTER", 2)
    return request.param


@pytest.mark.parametrize("text,overrides", [
    (DEEP, {}), (WIDE, {}), (WALK, {}), (SYNC, {}), (VALUES, {}),
    (GARDEN, {"BATTERY": "5"}), (GARDEN, {"BATTERY": "4", "slip": "true"}),
])
def test_graph_explorer_gives_the_level_explorers_mdp(text, overrides, settings_,
                                                      monkeypatch) -> None:
    graph, ref = both(text, monkeypatch, **overrides)
    assert_same(graph, ref)


def test_deep_and_wide_models_of_one_size() -> None:
    deep, wide = build(DEEP), build(WIDE)
    assert deep.n_states == wide.n_states == 3002
    assert deep.n_transitions == wide.n_transitions
    assert (deep.valuations[:-1, 0] == np.arange(3001)).all()  # BFS order along the chain
    assert (wide.valuations[:-1, 0] == np.arange(3001)).all()  # BFS order in the tree


def test_the_deep_chain_is_explored_speculatively(monkeypatch) -> None:
    calls = []
    real = graph_module.Expander.expand

    def counting(self, codes):
        calls.append(len(codes))
        return real(self, codes)

    monkeypatch.setattr(graph_module.Expander, "expand", counting)
    build(DEEP)
    assert sum(calls) >= 3001 and len(calls) < 100  # not one call per BFS level


def rendered(text: str, monkeypatch, use_levels: bool) -> list[str]:
    with monkeypatch.context() as m:
        if use_levels:
            m.setattr(build_module, "explore", levels)
        try:
            build(text, check_termination=False)
        except PrefcError as exc:
            return [str(d.__dict__) for d in exc.diagnostics]
    return []


@pytest.mark.parametrize("text", [
    # an error deep in the chain; a deadlock; an error only in unreachable states
    DEEP.replace("[b] true -> end;", "[b] 6/(2000-x) > 0 -> end;"),
    DEEP.replace("[b] true -> end;", "[b] x < 2500 -> end;").replace("[a] x < N", "[a] x < 2700"),
    DEEP.replace("[a] x < N -> (x'=x+1);", "[a] x < N & x != 1000 -> (x'=x+1);")
        .replace("[b] true -> end;", "[b] x = 1000 | 6/(x-1500) > 0 -> end;"),
    DEEP.replace("x : [0..N]", "x : [0..1000]").replace("N = 3000", "N = 1200"),
])
def test_diagnostics_are_the_level_explorers(text, settings_, monkeypatch) -> None:
    assert rendered(text, monkeypatch, False) == rendered(text, monkeypatch, True)


def test_too_many_states_is_reported_as_before(monkeypatch) -> None:
    """Both explorers stop past the limit with E0508; the graph explorer reports it at once
    (no second exploration) with the reachable states it has reached by then."""
    stopped = {}
    for use_levels in (False, True):
        with monkeypatch.context() as m:
            if use_levels:
                m.setattr(build_module, "explore", levels)
            with pytest.raises(PrefcError) as exc:
                build(DEEP, max_states=1000)
            [d] = exc.value.diagnostics
            assert d.code == "E0508" and "more than 1,000 reachable states" in d.message
            stopped[use_levels] = int(re.search(r"stopped exploring at ([\d,]+)",
                                                d.message)[1].replace(",", ""))
    assert stopped[True] == 1001
    assert 1001 <= stopped[False] <= 3001  # states of the chain it has reached


def test_a_deep_model_past_the_limit_stops_at_once() -> None:
    """A counter over 0..10^9 at --max-states 200,000: one graph exploration, not 200,000
    BFS rounds of the level explorer after it (which took minutes)."""
    text = DEEP.replace("const int N = 3000;", "const int N = 1000000000;")
    with pytest.raises(PrefcError) as exc:
        build(text, max_states=200_000)
    assert [d.code for d in exc.value.diagnostics] == ["E0508"]


@settings(max_examples=150, deadline=None)
@given(models())
def test_random_modular_models(model) -> None:
    text = to_text(*model)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(graph_module, "SPEC_AFTER", 0)
        mp.setattr(graph_module, "SPEC_START", 4)
        mp.setattr(graph_module, "SPEC_MIN", 2)
        try:
            graph = build(text, check_termination=False)
        except PrefcError as exc:
            graph_err = [str(d.__dict__) for d in exc.diagnostics]
            graph = None
        mp.setattr(build_module, "explore", levels)
        try:
            ref = build(text, check_termination=False)
        except PrefcError as exc:
            assert graph is None, text
            assert graph_err == [str(d.__dict__) for d in exc.diagnostics], text
            return
    assert graph is not None, text
    assert_same(graph, ref)


# speculation expands (1, 0) and (1, 1), which nothing reaches, and meets m0's two `[]`
# commands enabled at once there (a diagnostic): the speculative block is abandoned, but its
# ids stay given out, so the ids are no longer the BFS numbering (found by hypothesis; the
# explorer used to notice the mismatch at the end and fall back to the level explorer)
ABANDONED = """mdp {
  module m0 { v0 : [0..1] init 0;
    [] v0 != 0 -> 1/1:(v0'=v0);
    [] v0 != 0 -> 1/1:(v0'=v0); }
  module m1 { v1 : [0..1] init 0; [] v0 != 1 -> 1/1:(v1'=min(v1+1,1)); }
}"""


def test_an_abandoned_speculation_keeps_the_bfs_numbering(monkeypatch) -> None:
    from prefc.base.diagnostics import Reporter
    from prefc.mdp.expand import Expander
    from prefc.spec.model import check_model
    from prefc.spec.names import collect

    from .mdp_util import items_of

    monkeypatch.setattr(graph_module, "SPEC_AFTER", 0)
    monkeypatch.setattr(graph_module, "SPEC_START", 4)
    monkeypatch.setattr(graph_module, "SPEC_MIN", 2)
    model = check_model(collect(items_of(ABANDONED), Reporter()), {})
    assert model is not None
    ex = Expander(model, Reporter())
    explorer = graph_module.GraphExplorer(model, ex, 100, 64, 1 << 10)
    res = explorer.run()  # no Fallback
    assert explorer.spec_failures == 1 and explorer.n_ids > explorer.n_reached
    assert res.codes.tolist() == [0, 1]  # (0,0) then (0,1); the speculated ids are dropped
    graph, ref = both(ABANDONED, monkeypatch)
    assert_same(graph, ref)
    assert graph.n_states == 3  # two states and s⊥


PRISM = Path(__file__).resolve().parent / "data" / "prism"


@pytest.mark.parametrize(("name", "defines"), [
    ("coin2.nm", {"K": "4"}), ("zeroconf.nm", {"reset": "true", "N": "20", "K": "2", "err": "0"}),
    ("wlan0.nm", {"TRANS_TIME_MAX": "10"}), ("firewire_abst.nm", {"delay": "3", "fast": "0.5"}),
    ("leader3.nm", {}), ("csma2_2.nm", {}), ("phil_lss3.nm", {"K": "3"}),
])
def test_tabulated_commands_give_the_expressions_mdp(name, defines, monkeypatch) -> None:
    """Commands read from their tables (from the first block on; stacked, or one table each)
    and evaluated from their expressions (never tabulated) give the same MDP, on PRISM's
    models nobody here wrote."""
    mdps = []
    for after, joint in ((10**9, True), (0, True), (0, False)):
        with monkeypatch.context() as m:
            m.setattr(tables_module, "TABLE_AFTER", after)
            real = tables_module.build_stack
            m.setattr(expand_module, "build_stack",
                      lambda model, cmds, limit, reads, real=real, joint=joint: real(
                          model, cmds, limit, joint, reads))
            mdps.append(compile_file(PRISM / name, Options(overrides=dict(defines))).mdp)
    assert_same(mdps[0], mdps[1])
    assert_same(mdps[0], mdps[2])


def test_a_tabulated_action_is_one_gather(monkeypatch) -> None:
    """The deep chain's actions get stacked tables (x has 3001 valuations), and a table
    marks where an update would leave the range: there the block is evaluated and reported."""
    built = []
    real = expand_module.build_stack

    def recording(model, cmds, limit, reads):
        table = real(model, cmds, limit, reads=reads)
        built.append(table)
        return table

    monkeypatch.setattr(expand_module, "build_stack", recording)
    build(DEEP)
    step = next(t for t in built if t is not None and t.D.any())
    assert step.P.shape == (3001, 1) and step.names == ("x",) and step.const
    assert (step.D[:, 0] == 1).all() and step.bad is not None and step.bad.tolist() == [
        [False] * 3000 + [True]]  # x' = 3001 is out of range (where the guard is false)
    assert step.guard.tolist() == [[True] * 3000 + [False]]


def test_valuations_are_decoded_when_first_read() -> None:
    """An explored MDP's valuations are a function until read; then the array of every
    state's variables (s⊥ all -1), kept, and carried over by dataclasses.replace."""
    mdp = build(WIDE, check_termination=False)
    assert callable(mdp.__dict__["_valuations"])
    vals = mdp.valuations
    assert vals is mdp.valuations and vals.shape == (mdp.n_states, 1)
    assert sorted(vals[:-1, 0].tolist()) == list(range(mdp.n_states - 1))
    assert vals[-1].tolist() == [-1] and vals.flags.f_contiguous
    assert dataclasses.replace(mdp).valuations is vals
    assert ExplicitMDP.valuations is None  # the field's default


def test_the_hashed_code_index_maps_every_code_it_was_given() -> None:
    """The sparse index (a hash table probed for whole arrays) against a dict: codes added
    in batches of any size (through several resizes), looked up with codes never added."""
    rng = np.random.default_rng(7)
    index = graph_module.CodeIndex(1 << 60, 0)
    ref: dict[int, int] = {}
    for _ in range(40):
        batch = np.unique(rng.integers(0, 1 << 59, int(rng.integers(1, 4000))))
        batch = batch[[c not in ref for c in batch.tolist()]]
        rng.shuffle(batch)
        ids = np.arange(len(ref), len(ref) + len(batch))
        index.add(batch, ids)
        ref.update(zip(batch.tolist(), ids.tolist(), strict=True))
        probe = np.concatenate([batch[:200], rng.integers(0, 1 << 59, 200),
                                np.array(list(ref)[:100])])
        assert index.lookup(probe).tolist() == [ref.get(c, -1) for c in probe.tolist()]
    assert 2 * len(ref) <= len(index.keys)


def test_codes_added_from_where_their_lookup_ended_are_found() -> None:
    """New codes probed from the empty slots their lookup met (repeated codes in one
    lookup, several new codes ending at one empty slot) map as a dict does, through
    resizes."""
    rng = np.random.default_rng(11)
    index = graph_module.CodeIndex(1 << 60, 0)
    ref: dict[int, int] = {}
    shared = 0
    for _ in range(30):
        codes = rng.integers(0, 1 << 59, 64)[rng.integers(0, 64, 300)]  # with repeats
        known = index.lookup(codes)
        assert known.tolist() == [ref.get(c, -1) for c in codes.tolist()]
        new, first = np.unique(codes[known < 0], return_index=True)
        ids = np.arange(len(ref), len(ref) + len(new))
        ends = index.ends[known < 0][first]
        shared += len(ends) - len(np.unique(ends))
        index.add(new, ids, ends)
        ref.update(zip(new.tolist(), ids.tolist(), strict=True))
        probe = np.concatenate([codes, rng.integers(0, 1 << 59, 50)])
        assert index.lookup(probe).tolist() == [ref.get(c, -1) for c in probe.tolist()]
    assert len(ref) > 1000 and index.n == len(ref) and shared > 0


def test_the_dense_code_index_maps_every_code_it_was_given() -> None:
    """The dense index (zeroed table of id + 1) against a dict, id 0 included."""
    rng = np.random.default_rng(3)
    index = graph_module.CodeIndex(1 << 16, 1 << 16)
    codes = rng.permutation(1 << 16)[:5000]
    index.add(codes[:3000], np.arange(3000))
    index.add(codes[3000:], np.arange(3000, 5000))
    probe = rng.integers(0, 1 << 16, 4000)
    ref = dict(zip(codes.tolist(), range(5000), strict=True))
    assert index.lookup(probe).tolist() == [ref.get(c, -1) for c in probe.tolist()]
    assert index.lookup(codes[:1]).tolist() == [0]


def test_a_code_index_turns_dense_once_the_lookups_pay_for_it() -> None:
    """A space between the dense limit and DENSE_LATER times it is hashed until the codes
    looked up number a DENSE_AFTER-th of it, then dense: the same ids before and after."""
    space = 4096
    index = graph_module.CodeIndex(space, space // codes_module.DENSE_LATER)
    assert index.later and index.dense is None
    codes = np.random.default_rng(9).permutation(space)[:600]
    index.add(codes[:300], np.arange(300))
    probe = codes[::3]
    want = [i if i < 300 else -1 for i in range(0, 600, 3)]
    assert index.lookup(probe).tolist() == want and index.dense is None  # 200 codes
    assert index.lookup(probe).tolist() == want and index.dense is not None  # 400 >= 256
    index.add(codes[300:], np.arange(300, 600))
    assert index.lookup(probe).tolist() == list(range(0, 600, 3))
    assert not graph_module.CodeIndex(space, space // 8).later  # too large: hashed for good


def test_the_chunked_range_helpers_equal_their_plain_forms(monkeypatch) -> None:
    """take_ranges and remap, with chunks of 7 entries, against indexing with ranges()."""
    monkeypatch.setattr(codes_module, "CHUNK", 7)
    rng = np.random.default_rng(5)
    lengths = rng.integers(0, 5, 60)
    lengths[:3] = 0
    starts = rng.integers(0, 100, 60)
    a, b = rng.integers(-1, 50, 110), rng.random(110)
    idx = codes_module.ranges(starts, lengths)
    got_a, got_b = codes_module.take_ranges([a, b], starts, lengths)
    assert got_a.tolist() == a[idx].tolist() and got_b.tolist() == b[idx].tolist()
    assert [x.tolist() for x in codes_module.take_ranges([a], starts, lengths * 0)] == [[]]
    table = rng.permutation(50)
    assert codes_module.remap(a.copy(), table).tolist() == [
        -1 if x < 0 else int(table[x]) for x in a.tolist()]
    assert codes_module.offsets(lengths).tolist() == [0, *np.cumsum(lengths).tolist()]


@pytest.mark.parametrize("space", [50, 1 << 60])
def test_entries_are_ordered_as_by_lexsort(space) -> None:
    """The combined-key order (small spaces) and the fallback (a key past 2^62) are
    np.lexsort((succ, grp, st)), ties in their first order (the merge sums in it)."""
    rng = np.random.default_rng(11)
    st, grp = rng.integers(0, 30, 2000), rng.integers(0, 6, 2000)
    succ = rng.integers(-1, 50, 2000)
    got = combine_module._entry_order(st, grp, succ, 6, space)
    assert got.tolist() == np.lexsort((succ, grp, st)).tolist()


@pytest.mark.parametrize("num", [[1, 2, 1, 0, 3], [1, 2, 1, 0, 3, 1 << 40], [-1, 2, 1]])
def test_exact_texts_by_counting_equal_those_by_sorting(num) -> None:
    """The counting path (numerators in a short range) and the sorting one give the same
    texts: every entry whose float is not exact, with its fraction."""
    den = 3 if max(num) < 10 else 3 << 40
    got = exact_texts(np.array(num, dtype=np.int64), den)
    want = {i: f"{Fraction(x, den).numerator}/{Fraction(x, den).denominator}"
            for i, x in enumerate(num) if Fraction(repr(x / den)) != Fraction(x, den)}
    assert got == want and got


# the first `[a]` command reads x and y (4503 valuations: more than a first table covers),
# its guard only y, its update of x both (no split table either): it starts with its
# guard tabulated and is tabulated whole later
UPGRADE = """mdp { module m { x : [0..1500] init 0; y : [0..2] init 0;
  [a] y = 0 -> (x'=min(x+1+y,1500)) & (y'=1);
  [a] y = 1 -> (y'=0);
  [b] true -> end; } }"""


def test_a_guard_only_command_is_tabulated_whole_later(monkeypatch) -> None:
    """A command of a CommandList with only its guard tabulated is tabulated whole once the
    blocks met allow its 4503 valuations; the MDP stays the level explorer's and that of
    the commands evaluated from their expressions."""
    monkeypatch.setattr(explore_module, "FULL_SPACE_LIMIT", 0)  # blocks, not the space
    upgraded = []
    real = expand_module.build_table

    def recording(model, cmd, var_ids, limit, reads):
        table = real(model, cmd, var_ids, limit, reads)
        if table is not None and table.guard.shape[0] == 4503:
            upgraded.append(limit)
        return table

    monkeypatch.setattr(expand_module, "build_table", recording)
    graph, ref = both(UPGRADE, monkeypatch)
    assert upgraded and upgraded[0] > tables_module.TABLE_LIMIT
    assert_same(graph, ref)
    with monkeypatch.context() as m:
        m.setattr(tables_module, "TABLE_AFTER", 10**9)
        plain = build(UPGRADE, check_termination=False)
    assert_same(graph, plain)
    assert graph.n_states == 2 * 1500 + 2  # (0, 0), (x, 1) and (x, 0) for x = 1..1500, s⊥


def test_a_command_list_tabulated_whole_is_one_gather(monkeypatch) -> None:
    """Once every command of a CommandList is tabulated whole, its tables are laid end to
    end (one gather per block for the guards, one for the distributions): on PRISM's
    zeroconf the MDP stays that of the commands evaluated from their expressions."""
    import prefc.mdp.stacked as stacked_module

    flats = []
    real_flat = stacked_module.flat_tables

    def recording(lst):
        got = real_flat(lst)
        if got is not None and all(got is not f for f in flats):
            flats.append(got)
        return got

    defines = {"reset": "true", "N": "20", "K": "2", "err": "0"}
    with monkeypatch.context() as m:
        m.setattr(tables_module, "TABLE_AFTER", 10**9)
        plain = compile_file(PRISM / "zeroconf.nm", Options(overrides=defines)).mdp
    with monkeypatch.context() as m:
        m.setattr(tables_module, "TABLE_AFTER", 0)
        m.setattr(stacked_module, "flat_tables", recording)
        real = tables_module.build_stack
        m.setattr(expand_module, "build_stack", lambda model, cmds, limit, reads: real(
            model, cmds, limit, False, reads))
        flat = compile_file(PRISM / "zeroconf.nm", Options(overrides=defines)).mdp
    assert len(flats) >= 2 and any(len(f.offsets) >= 2 for f in flats)
    for f in flats:  # each command's table at its offset, padded to the most branches
        assert f.P.shape[0] == f.guard.shape[0] and (f.P.sum(axis=1)[f.guard] > 0).all()
    assert_same(flat, plain)


def test_level_order_is_breadth_first_in_row_order() -> None:
    """The level-by-level renumbering against a plain breadth-first search (a deque) on
    random graphs with repeated successors, s⊥ entries (-1), unreachable states and empty
    rows; and None past the level bound."""
    from collections import deque

    rng = np.random.default_rng(3)
    for _ in range(30):
        n = int(rng.integers(1, 300))
        lengths = rng.integers(0, 5, n)
        starts = np.concatenate([[0], np.cumsum(lengths)[:-1]]).astype(np.int64)
        succ = rng.integers(-1, n, int(lengths.sum()))
        order, seen, todo = [0], {0}, deque([0])
        while todo:
            s = todo.popleft()
            for t in succ[starts[s]:starts[s] + lengths[s]].tolist():
                if t >= 0 and t not in seen:
                    seen.add(t)
                    order.append(t)
                    todo.append(t)
        got = graph_module.level_order(starts, starts + lengths, succ, n + 1)
        assert got is not None and got.tolist() == order
    chain = np.arange(1, 11)  # 0 -> 1 -> ... -> 10: 11 levels
    starts = np.arange(11)
    assert graph_module.level_order(starts, starts + 1, np.append(chain, -1), 5) is None


@pytest.mark.parametrize("text", [DEEP, WIDE, WALK, SYNC, VALUES])
def test_the_renumbering_by_levels_gives_scipys_order(text, monkeypatch) -> None:
    """The renumbering of a speculative exploration level by level (every model) and by one
    search in scipy (none) give the same MDP, the level explorer's."""
    mdps, calls = [], []
    real = graph_module.level_order
    for per_level in (0, 10**12):  # level by level always; never
        with monkeypatch.context() as m:
            m.setattr(graph_module, "BFS_ENTRIES_PER_LEVEL", per_level)
            m.setattr(graph_module, "level_order",
                      lambda a, b, c, d: calls.append(real(a, b, c, d)) or calls[-1])
            mdps.append(build(text, check_termination=False))
    # speculated: renumbered level by level the first time only, within the bound on the
    # levels (batches and speculative states)
    assert len(calls) == 1 and calls[0] is not None
    assert_same(mdps[0], mdps[1])
    _, ref = both(text, monkeypatch)
    assert_same(mdps[0], ref)


# reached only deep in a chain: a constant negative probability (no longer evaluated per
# state when it is a plain one); an update whose bounds may leave the range (checked) next
# to one whose bounds cannot (not checked per state)
CHECKED = """mdp { module m { x : [0..400] init 0; y : [0..400] init 0;
  [a] x < 400 -> 0.5:(x'=x+1) & (y'=x) + 0.5:(x'=x+1);
  [b] x = 300 -> -0.5:(y'=0) + 1.5:(y'=1);
  [c] x >= 350 -> (y'=y+60);
  [d] true -> end; } }"""
NEGATIVE = CHECKED.replace("(y'=y+60)", "(y'=min(y+60, 400))")
RANGE = CHECKED.replace("-0.5:(y'=0) + 1.5:(y'=1)", "0.5:(y'=0) + 0.5:(y'=1)")


@pytest.mark.parametrize("tabulate", [False, True])
@pytest.mark.parametrize(("text", "code", "where"), [
    (NEGATIVE, "E0503", "x=300"), (RANGE, "E0504", "`y` would become")])
def test_checks_skipped_per_state_still_report_at_reachable_valuations(
        text, code, where, tabulate, monkeypatch) -> None:
    """E0503 (a constant negative probability) and E0504 (y + 60 beyond 400) are reported at
    the reachable valuations the level explorer names, from expressions and from tables;
    `(y'=x)` cannot leave y's range and is not checked per state: with both problems
    removed the MDP is the level explorer's."""
    monkeypatch.setattr(tables_module, "TABLE_AFTER", 0 if tabulate else 10**9)
    got = rendered(text, monkeypatch, False)
    assert got == rendered(text, monkeypatch, True)
    assert len(got) == 1 and code in got[0] and where in got[0]
    fixed = NEGATIVE.replace("-0.5:(y'=0) + 1.5:(y'=1)", "0.5:(y'=0) + 0.5:(y'=1)")
    assert rendered(fixed, monkeypatch, False) == []
    graph, ref = both(fixed, monkeypatch)
    assert_same(graph, ref)


def test_joined_pairs_with_one_command_per_state_as_with_several() -> None:
    """The enabled pairs of synchronising modules, where each module has one enabled
    command per state (no repeats) and where some have several, against itertools."""
    import itertools

    from prefc.mdp.combine import joined_pairs

    rng = np.random.default_rng(5)
    for trial in range(60):
        n, sizes = int(rng.integers(1, 40)), rng.integers(1, 4, int(rng.integers(2, 4)))
        if trial % 2:  # one command per module and state (or none)
            guards = []
            for size in sizes:
                pick = rng.integers(-1, size, n)
                guards.append(np.array([pick == c for c in range(size)]))
        else:
            guards = [rng.random((int(size), n)) < 0.4 for size in sizes]
        active = rng.random(n) < 0.9
        want = [(combo, s) for combo in itertools.product(*(range(int(k)) for k in sizes))
                for s in range(n)
                if active[s] and all(g[c, s] for g, c in zip(guards, combo, strict=True))]
        state, choice, rank = joined_pairs(guards, active)
        assert [(tuple(choice[:, i].tolist()), int(state[i])) for i in range(len(state))] == want
        combos = [c for c, _ in want]
        assert rank.tolist() == [sorted(set(combos)).index(c) for c in combos]
