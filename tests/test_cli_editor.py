"""CLI conveniences: several files and stdin for `check`, colour, `--version`, PRISM help."""

from __future__ import annotations

import json
import os

from typer.testing import CliRunner

from prefc import __version__
from prefc.cli import app

from .conftest import EXAMPLES, ROOT

BAD = ROOT / "tests" / "diagnostics" / "E0106_missing_semicolon.pref"


def run(*args: str, input: str | None = None, env: dict | None = None):
    return CliRunner().invoke(app, list(args), input=input, env=env)


def test_version() -> None:
    result = run("--version")
    assert result.exit_code == 0 and result.stdout.strip() == f"prefc {__version__}"


def test_check_several_files_exits_with_the_worst() -> None:
    result = run("check", str(EXAMPLES / "garden.pref"), str(BAD), "--format", "json")
    assert result.exit_code == 1
    found = json.loads(result.stdout)
    assert [d["code"] for d in found] == ["E0106", "E0106", "E0106"]
    assert {d["span"]["file"] for d in found} == {str(BAD)}
    assert found[0]["fixes"][0]["edits"][0]["text"] == ";"


def test_check_reads_stdin() -> None:
    result = run("check", "-", "--format", "short", input="prop a\ngoal g = F a;\n")
    assert result.exit_code == 1
    assert result.stderr.startswith("<stdin>:1:7: error[E0106]: missing `;` after `a`")


def test_colour_on_request_and_never_with_no_color() -> None:
    assert "\x1b[1;31merror[E0106]" in run("check", str(BAD), "--color", "always").stderr
    assert "\x1b[" not in run("check", str(BAD), "--color", "never").stderr
    plain = run("check", str(BAD), env={**os.environ, "NO_COLOR": "1"}).stderr
    assert "\x1b[" not in plain and "error[E0106]" in plain


def test_pasted_prism_model_gets_prism_help() -> None:
    result = run("check", "-", input="mdp\nconst int N = 2;\nmodule m\n  x : [0..N] init 0;\n"
                                     "  [a] x < N -> (x'=x+1);\nendmodule\n")
    assert result.exit_code == 1
    assert "inside `mdp { ... }`" in result.stderr
    assert "`module name { ... }` (braces instead of `endmodule`)" in result.stderr
    assert result.stderr.count("error[") == 2  # the rest of the PRISM module is no cascade


def test_every_explain_example_triggers_its_code() -> None:
    from prefc.base.examples import EXAMPLES
    from prefc.cli.core import example_diagnostics

    for code in EXAMPLES:
        assert code in {d.code for d in example_diagnostics(code)}, code
        result = run("explain", code)
        assert result.exit_code == 0 and f"[{code}]" in result.stdout


def test_the_bare_prism_example_is_solved_and_asks_for_a_preference() -> None:
    """E0516 comes from `prefc solve` on a PRISM file: its example is a .nm model, compiled
    (it compiles) and then solved, and prefc's answer is shown located in it."""
    result = run("explain", "E0516")
    assert result.exit_code == 0
    assert "module coin" in result.stdout
    assert "coin.nm:1:1: error[E0516]" in result.stdout
    assert "without a preference" in result.stdout and 'mdp from "coin.nm"' in result.stdout
