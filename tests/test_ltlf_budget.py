"""The resource guard on translation: every stage of one goal's LTLf → DFA keeps within a
state and an edge limit, stops early with E0403 at the goal, and changes nothing below it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from prefc.cli import app
from prefc.logic import cube_pairs, cubes
from prefc.logic import symbolic as sym
from prefc.logic.alphabet import powerset_alphabet
from prefc.logic.budget import TranslationTooLarge, current_limits, translation_limits
from prefc.logic.families import gfand, read_formula
from prefc.logic.flat_product import flat_product
from prefc.logic.progression import ltlf_to_dfa_by_letters
from prefc.logic.symbolic_progression import ltlf_to_symbolic

SPEC = """prop a; prop b; prop c; prop d;
goal small = F a;
goal big = G (F a & F b & F c & F d);
alphabet powerset;
"""


def run(*args: str) -> tuple[int, str]:
    result = CliRunner().invoke(app, [str(a) for a in args])
    return result.exit_code, result.stderr + result.stdout


def test_a_goal_beyond_the_limit_is_a_located_error(tmp_path: Path) -> None:
    spec = tmp_path / "goals.pref"
    spec.write_text(SPEC, encoding="utf-8")
    code, out = run("check", spec, "--max-pdfa-states", "6")
    assert code == 1, out
    assert f"{spec}:3:6: error[E0403]: the DFA of goal `big` has more than 6 states" in out
    assert "raise --max-pdfa-states N" in out
    assert "Traceback" not in out
    code, out = run("check", spec, "--max-pdfa-states", "40")  # above every stage
    assert code == 0 and "E0403" not in out, out


def test_under_the_limit_the_output_is_unchanged(tmp_path: Path) -> None:
    spec = tmp_path / "goals.pref"
    spec.write_text(SPEC, encoding="utf-8")
    plain = run("compile", spec, "--emit", "pdfa")
    assert plain[0] == 0, plain[1]
    assert run("compile", spec, "--emit", "pdfa", "--max-pdfa-states", "40") == plain


@pytest.mark.parametrize("text", [
    "G (F a & F b & F c & F d)",
    "(a U b) & G (c -> X[!] d) & F (a & !c)",
    "!(F a <-> G (b | X[!] c))",
])
def test_limits_above_every_stage_leave_the_translation_alone(text: str) -> None:
    f = read_formula(text)
    free = ltlf_to_symbolic(f)
    with translation_limits(10_000, 100_000):
        bound = ltlf_to_symbolic(f)
    assert bound.edges == free.edges
    assert (bound.accepting == free.accepting).all()
    assert current_limits().max_states is None  # the block restores the previous limits


def test_progression_stops_at_the_state_limit() -> None:
    f = read_formula("F(a & X[!](b & X[!](c & X[!] d)))")  # one temporal leaf
    n = ltlf_to_symbolic(f).n_states  # progression visits at least the minimal DFA's states
    with translation_limits(n - 1, None), pytest.raises(TranslationTooLarge) as got:
        ltlf_to_symbolic(f)
    assert got.value.what == "states" and got.value.limit == n - 1 and got.value.size >= n
    letters = powerset_alphabet(sorted(f.atoms))
    with translation_limits(n - 1, None), pytest.raises(TranslationTooLarge):
        ltlf_to_dfa_by_letters(f, letters)


def test_pair_product_stops_at_the_edge_limit() -> None:
    f = read_formula("(F a & F b) & (G (c -> X[!] d) & F (a & c))")
    d = ltlf_to_symbolic(f)  # small conjuncts: the products run on tuples
    with translation_limits(None, d.n_edges - 1), pytest.raises(TranslationTooLarge) as got:
        ltlf_to_symbolic(f)
    assert got.value.what == "edges" and got.value.size >= d.n_edges


def test_flat_product_stops_at_the_edge_limit(monkeypatch) -> None:
    f = gfand(10)  # its last product runs on edge arrays (BDD guards: no cube rows)
    monkeypatch.setattr(sym, "CUBES_UP_TO", -1)
    d = ltlf_to_symbolic(f)
    sizes: list[int] = []

    def spy(*args, **kwargs):
        p = flat_product(*args, **kwargs)
        sizes.append(len(p.guards))
        return p

    monkeypatch.setattr(sym, "flat_product", spy)
    assert ltlf_to_symbolic(f).edges == d.edges
    assert sizes, "no product ran on edge arrays"
    largest = max(sizes)
    with translation_limits(None, largest - 1), pytest.raises(TranslationTooLarge) as got:
        ltlf_to_symbolic(f)
    assert got.value.what == "edges" and got.value.size >= largest
    with translation_limits(None, largest):
        assert ltlf_to_symbolic(f).edges == d.edges


@pytest.mark.parametrize("text", ["G p1 & F p2 & F p3 & F p4 & F p5 & F p6 & F p7 & F p8 & F p9",
                                  "G (F a & F b & F c & F d) & (a U (b | X[!] c))"])
def test_cube_product_stops_at_the_edge_limit(monkeypatch, text: str) -> None:
    f = read_formula(text)
    d = ltlf_to_symbolic(f)
    monkeypatch.setattr(sym, "FLAT_FROM", 0)  # every product of two on cube rows
    monkeypatch.setattr(sym, "CUBES_PER_EDGE", float("inf"))
    monkeypatch.setattr(sym, "CUBES_SHARED", float("inf"))
    sizes: list[int] = []
    for module, name in ((cubes, "product"), (cube_pairs, "pair_product")):
        def spy(*args, _product=module.__dict__[name], **kwargs):
            p = _product(*args, **kwargs)
            code = p.src * (len(p.comps) + 1) + p.tgt
            sizes.append(len(np.unique(code)))  # guarded edges: distinct (source, target)
            return p

        monkeypatch.setattr(module, name, spy)
    assert ltlf_to_symbolic(f).same_as(d)
    largest = max(sizes)
    with translation_limits(None, largest - 1), pytest.raises(TranslationTooLarge) as got:
        ltlf_to_symbolic(f)
    assert got.value.what == "edges" and got.value.size >= largest
    with translation_limits(None, largest):
        assert ltlf_to_symbolic(f).same_as(d)


def test_the_pdfa_of_guards_stops_at_its_edge_limit(tmp_path: Path) -> None:
    # 17 props: the powerset stays symbolic; the PDFA of four `F x` has 17 states (with the
    # completion's); its unminimised product, up to 96 guarded edges
    spec = tmp_path / "edges.pref"
    props = "".join(f"prop {chr(ord('a') + i)}; " for i in range(17))
    spec.write_text(props + "\ngoal ga = F a; goal gb = F b; goal gc = F c; goal gd = F d;\n"
                    "prefer { ga > gb; gb > gc; gc > gd; }\nalphabet powerset;\n",
                    encoding="utf-8")
    code, out = run("check", spec, "--max-pdfa-states", "17")
    assert code == 1, out
    assert "error[E0403]: the PDFA of 4 goals has more than 85 guarded edges (stopped at 86)" \
        in out
    plain = run("compile", spec, "--emit", "pdfa")
    assert plain[0] == 0, plain[1]
    assert run("compile", spec, "--emit", "pdfa", "--max-pdfa-states", "20") == plain


def test_a_pair_product_layer_is_held_to_the_limit_before_it_is_built(monkeypatch) -> None:
    """A conjunction of parts over disjoint atoms whose edges multiply (every part keeps two
    pending obligations): a single BFS layer of the last product would hold more pairs of
    edges than the limit, so it stops before building that layer's arrays."""
    parts = [f"!(G (a{i} -> F b{i}) & G (c{i} -> F d{i}))" for i in range(5)]
    f = read_formula(" & ".join(f"({p})" for p in parts))
    built: list[int] = []

    def spy(start, count, _ranges=cubes.ranges):
        built.append(int(np.sum(count)))
        return _ranges(start, count)

    monkeypatch.setattr(cubes, "ranges", spy)  # the layered product's
    monkeypatch.setattr(sym, "DIAGRAMS_DEGREE", float("inf"))  # wide, yet on rows
    d = ltlf_to_symbolic(f)
    assert d.n_states == 4 ** 5  # the pending obligations: all distinguishable
    layer = max(built)
    limit = layer // 2
    built.clear()
    with translation_limits(None, limit), pytest.raises(TranslationTooLarge) as got:
        ltlf_to_symbolic(f)
    assert got.value.what == "edges" and got.value.size > limit
    assert max(built, default=0) <= limit  # no layer beyond the limit was built
