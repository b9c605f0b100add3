"""Full-space expansion (prefc.mdp.graph_explore): a small valuation space expanded whole,
in one pass, gives exactly the level explorer's MDP and diagnostics; evaluation problems at
unreachable valuations are not reported, those at reachable ones are reported as before."""

from __future__ import annotations

from pathlib import Path

import pytest

import prefc.mdp.build as build_module
import prefc.mdp.explore as explore_module
import prefc.mdp.graph_explore as graph_module
from prefc.base.diagnostics import PrefcError
from prefc.compiler import Options, compile_file

from .mdp_util import build
from .test_explore_graph import DEEP, GARDEN, SYNC, VALUES, WALK, WIDE, assert_same

ROOT = Path(__file__).resolve().parent.parent
PRISM = ROOT / "tests" / "data" / "prism"


@pytest.fixture
def spaces(monkeypatch) -> list[tuple[int, bool]]:
    """Full-space expansion from the first batch on; records (block size, diagnostic met)
    of every expansion."""
    monkeypatch.setattr(explore_module, "FULL_SPACE_LIMIT", 1 << 20)
    monkeypatch.setattr(graph_module, "FULL_SPACE_BATCH", 1 << 20)
    monkeypatch.setattr(graph_module, "FULL_SPACE_SPLIT", 64)
    calls: list[tuple[int, bool]] = []
    real = graph_module.Expander.expand

    def recording(self, codes):
        out = real(self, codes)
        calls.append((len(codes), self.found))
        return out

    monkeypatch.setattr(graph_module.Expander, "expand", recording)
    return calls


ORIGINAL = explore_module.explore


def levels(model, max_states, **kw):
    return ORIGINAL(model, max_states, levels=True, **kw)


def reference(monkeypatch, fn):
    with monkeypatch.context() as m:
        m.setattr(build_module, "explore", levels)
        return fn()


@pytest.mark.parametrize(("text", "overrides"), [
    (DEEP, {}), (WIDE, {}), (WALK, {}), (SYNC, {}), (VALUES, {}),
    (GARDEN, {"BATTERY": "5"}), (GARDEN, {"BATTERY": "4", "slip": "true"}),
])
def test_pref_models_give_the_level_explorers_mdp(text, overrides, spaces, monkeypatch) -> None:
    graph = build(text, overrides=overrides, check_termination=False)
    assert sum(n for n, _ in spaces) >= graph.n_states - 1  # the whole space, at once
    ref = reference(monkeypatch, lambda: build(text, overrides=overrides,
                                               check_termination=False))
    assert_same(graph, ref)


@pytest.mark.parametrize(("name", "defines"), [
    ("coin2.nm", {"K": "4"}), ("firewire_abst.nm", {"delay": "3", "fast": "0.5"}),
    ("mutual3.nm", {}), ("phil_lss3.nm", {"K": "3"}), ("phil3.nm", {}), ("robot.nm", {}),
    ("mdp_simple.nm", {}), ("DJJL01-Ex2.nm", {}), ("jaeger.prism", {}),
    ("deadlock-rewards.prism", {}), ("csma2_2.nm", {}),
])
def test_prism_models_give_the_level_explorers_mdp(name, defines, spaces, monkeypatch) -> None:
    """PRISM's models nobody here wrote (those whose valuation space is expanded whole)."""
    def compiled():
        return compile_file(PRISM / name, Options(overrides=dict(defines))).mdp
    graph = compiled()
    ref = reference(monkeypatch, compiled)
    assert_same(graph, ref)


# x' = x+5 leaves the range, and 6/(y-5) divides by zero, only where y = 5: never reached
UNREACHABLE = """mdp { module m { x : [0..7] init 0; y : [0..5] init 0;
  [a] x < 7 & y < 3 -> 0.5:(x'=x+1) + 0.5:(y'=min(y+1,2));
  [b] y = 5 -> (x'=x+5);
  [c] 6/(y-5) < 0 -> end; } }"""


def test_problems_at_unreachable_valuations_are_not_reported(spaces, monkeypatch) -> None:
    graph = build(UNREACHABLE, check_termination=False)
    assert any(found for _, found in spaces)  # met while expanding the whole space
    ref = reference(monkeypatch, lambda: build(UNREACHABLE, check_termination=False))
    assert_same(graph, ref)
    assert graph.n_states == 8 * 3 + 1


@pytest.mark.parametrize("text", [
    UNREACHABLE.replace("y < 3", "y < 5").replace("min(y+1,2)", "y+1"),  # y = 5 reached
    UNREACHABLE.replace("[b] y = 5", "[b] y = 2"),  # x' = x+5 out of range at y = 2
    DEEP.replace("[b] true -> end;", "[b] 6/(2000-x) > 0 -> end;"),
])
def test_problems_at_reachable_valuations_are_reported_as_before(text, spaces,
                                                                 monkeypatch) -> None:
    def diagnostics():
        with pytest.raises(PrefcError) as exc:
            build(text, check_termination=False)
        return [str(d.__dict__) for d in exc.value.diagnostics]
    ours = diagnostics()
    assert any(found for _, found in spaces)
    assert ours == reference(monkeypatch, diagnostics) and ours


def test_a_deep_model_switches_to_the_whole_space_after_few_batches(monkeypatch) -> None:
    """By default a deep chain over 3001 valuations is expanded whole after a few batches
    (not one per BFS level), with the MDP of the level explorer."""
    calls = []
    real = graph_module.Expander.expand
    monkeypatch.setattr(graph_module.Expander, "expand",
                        lambda self, codes: calls.append(len(codes)) or real(self, codes))
    graph = build(DEEP, check_termination=False)
    assert len(calls) <= 3001 // graph_module.FULL_SPACE_BATCH + 2
    assert_same(graph, reference(monkeypatch, lambda: build(DEEP, check_termination=False)))


@pytest.mark.parametrize(("name", "defines"), [
    ("coin2.nm", {"K": "4"}), ("csma2_2.nm", {}), ("mutual3.nm", {}), ("leader3.nm", {}),
    ("zeroconf.nm", {"reset": "true", "N": "20", "K": "2", "err": "0"}),
])
def test_settled_probabilities_keep_the_level_explorers_mdp(name, defines, monkeypatch) -> None:
    """Without full-space expansion: commands whose constant probabilities are known used
    on a reachable state stop being recorded (Expander.settled), with the same MDP and the
    same exact probabilities as the level explorer."""
    monkeypatch.setattr(explore_module, "FULL_SPACE_LIMIT", 0)
    settled: list[int] = []
    real = graph_module.GraphExplorer._finish

    def finish(self):
        settled.append(len(self.ex.settled))
        return real(self)

    monkeypatch.setattr(graph_module.GraphExplorer, "_finish", finish)

    def compiled():
        return compile_file(PRISM / name, Options(overrides=dict(defines))).mdp
    graph = compiled()
    assert settled and settled[0] > 0
    ref = reference(monkeypatch, compiled)
    assert graph.probability_denominator == ref.probability_denominator
    assert_same(graph, ref)
