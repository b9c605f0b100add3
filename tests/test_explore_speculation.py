"""When the graph explorer speculates: on a steady narrow frontier (a deep chain), not on a
growing one, and a first speculation waits a batch more per SPEC_RENUMBER states reached
(a speculation costs a renumbering of every state at the end). The MDP is the level
explorer's either way."""

from __future__ import annotations

import prefc.mdp.graph_explore as graph_module
from prefc.base.diagnostics import Reporter
from prefc.mdp.expand import Expander
from prefc.spec.model import check_model
from prefc.spec.names import collect

from .mdp_util import items_of
from .test_explore_graph import DEEP, assert_same, both

# the frontier at BFS level k holds the states x + y + z = k: it grows (and shrinks) fast
GROWING = """mdp { module m { x : [0..30] init 0; y : [0..30] init 0; z : [0..30] init 0;
  [a] true -> (x'=min(x+1, 30)); [b] true -> (y'=min(y+1, 30));
  [c] true -> (z'=min(z+1, 30)); [d] true -> end; } }"""


def explored(text: str) -> graph_module.GraphExplorer:
    model = check_model(collect(items_of(text), Reporter()), {})
    assert model is not None
    explorer = graph_module.GraphExplorer(model, Expander(model, Reporter()), 10**6, 1 << 16,
                                          1 << 20)
    explorer.run()
    return explorer


def test_a_steady_narrow_frontier_is_speculated_on() -> None:
    explorer = explored(DEEP)
    assert explorer.speculated and explorer.n_speculative > 0


def test_a_growing_frontier_is_not_speculated_on(monkeypatch) -> None:
    explorer = explored(GROWING)
    assert not explorer.speculated and explorer.n_batches >= 90
    monkeypatch.setattr(graph_module, "SPEC_GROWTH", 10**6)  # growth allowed: it would
    assert explored(GROWING).speculated
    graph, ref = both(GROWING, monkeypatch)
    assert_same(graph, ref)


def test_a_first_speculation_waits_for_the_states_reached(monkeypatch) -> None:
    """The deep chain's 3001 states: with a batch to wait per 8 states, its first
    speculation comes later; per state, after the chain's end (none)."""
    first = explored(DEEP).n_batches
    monkeypatch.setattr(graph_module, "SPEC_RENUMBER", 8)
    later = explored(DEEP)
    assert later.speculated and later.n_batches > first
    monkeypatch.setattr(graph_module, "SPEC_RENUMBER", 1)
    assert not explored(DEEP).speculated
    graph, ref = both(DEEP, monkeypatch)
    assert_same(graph, ref)
