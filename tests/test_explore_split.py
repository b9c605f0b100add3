"""Commands reading too many variables for one table, tabulated with their updates apart
(:func:`prefc.mdp.tables.build_split`): the MDP and the diagnostics stay those of the
commands evaluated from their expressions, of the level explorer, and of Storm."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import prefc.mdp.expand as expand_module
import prefc.mdp.tables as tables_module
from prefc.compiler import Options, compile_file

from .mdp_util import build
from .prism_util import prefc_counts, storm_counts
from .test_explore_graph import assert_same, both, rendered

# `go` reads a..e (8^5 valuations, past the first table limit of 2^12), each update few
SPLIT = """mdp { module m {
  a : [0..7] init 0; b : [0..7] init 0; c : [0..7] init 0; d : [0..7] init 0;
  e : [0..7] init 0;
  [go] a < 7 -> 0.5:(a'=a+1) & (b'=min(b+a, 7)) & (e'=max(e-1, 0))
              + 0.5:(c'=min(c+d+1, 7)) & (d'=max(d-1, 0)) & (e'=min(e+1, 7));
  [back] a > 0 -> (a'=a-1) & (d'=min(d+1, 7));
  [stop] true -> end; } }"""
# e + 1 leaves e's range where e = 7 is reached
RANGE = SPLIT.replace("(e'=min(e+1, 7))", "(e'=e+1)")


def recorded(monkeypatch) -> list:
    """The split tables built (in the stacked tables and the expander's own)."""
    built: list = []
    for module in (tables_module, expand_module):
        real = module.build_split

        def recording(model, cmd, limit, real=real):
            table = real(model, cmd, limit)
            if table is not None:
                built.append(table)
            return table

        monkeypatch.setattr(module, "build_split", recording)
    return built


def test_a_split_table_gives_the_expressions_mdp(monkeypatch) -> None:
    """`go`'s table: its guard over a, its updates in two parts; laid end to end with its
    action's other commands (none here), its code changes read from the parts."""
    import prefc.mdp.stacked as stacked_module

    monkeypatch.setattr(tables_module, "TABLE_AFTER", 0)
    built = recorded(monkeypatch)
    flats = []
    real_flat = stacked_module.flat_tables

    def recording(lst):
        got = real_flat(lst)
        if got is not None and got.split:
            flats.append(got)
        return got

    monkeypatch.setattr(stacked_module, "flat_tables", recording)
    graph, ref = both(SPLIT, monkeypatch)
    assert built, "no split table was built"
    assert flats and flats[0].split == (0,) and not flats[0].D.any()
    go = built[0]
    assert go.names == ("a",) and go.guard.tolist() == [True] * 7 + [False]
    assert not go.D.any() and len(go.parts) == 2
    # each part over at most the limit's valuations, every update in one of them
    assert sorted(len(p.vars) for p in go.parts) == [1, 4]
    assert all(p.D.shape[1] <= tables_module.TABLE_LIMIT for p in go.parts)
    assert_same(graph, ref)
    with monkeypatch.context() as m:
        m.setattr(tables_module, "TABLE_AFTER", 10**9)
        plain = build(SPLIT, check_termination=False)
    assert_same(graph, plain)
    assert graph.n_states > 1000


def test_a_split_table_marks_where_an_update_leaves_its_range(monkeypatch) -> None:
    """e + 1 = 8 is marked in the part of e (whatever the branch's probability there), and
    E0504 is reported from the expressions at the state the level explorer names."""
    monkeypatch.setattr(tables_module, "TABLE_AFTER", 0)
    built = recorded(monkeypatch)
    got = rendered(RANGE, monkeypatch, False)
    assert got == rendered(RANGE, monkeypatch, True)
    assert len(got) == 1 and "E0504" in got[0] and "`e` would become 8" in got[0]
    part = next(p for p in built[0].parts if p.names == ("e",))
    assert part.bad is not None and part.bad.tolist() == [False] * 7 + [True]
    assert np.array_equal(part.D[1], np.ones(8, dtype=np.int64))


PRISM = """mdp
module m
  a : [0..7] init 0; b : [0..7] init 0; c : [0..7] init 0; d : [0..7] init 0;
  e : [0..7] init 0;
  [go] a < 7 -> 0.5:(a'=a+1) & (b'=min(b+a, 7)) & (e'=max(e-1, 0))
              + 0.5:(c'=min(c+d+1, 7)) & (d'=max(d-1, 0)) & (e'=min(e+1, 7));
  [back] a > 0 -> (a'=a-1) & (d'=min(d+1, 7));
endmodule
"""


@pytest.mark.parametrize("after", [0, 10**9])
def test_a_split_prism_model_counts_as_storm(after, tmp_path: Path, monkeypatch) -> None:
    path = tmp_path / "split.prism"
    path.write_text(PRISM, encoding="utf-8")
    monkeypatch.setattr(tables_module, "TABLE_AFTER", after)
    built = recorded(monkeypatch)
    mdp = compile_file(path, Options()).mdp
    assert bool(built) == (after == 0)
    assert prefc_counts(mdp) == storm_counts(str(path), {})
