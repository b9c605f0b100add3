"""Progress of long steps: the stages report it to a listener; nothing is shown when stderr
is not a terminal, and a report without a listener does nothing."""

from __future__ import annotations

from typer.testing import CliRunner

import prefc
from prefc.base import progress
from prefc.cli import app
from tests.conftest import EXAMPLES


def test_stages_report_to_a_listener(monkeypatch) -> None:
    monkeypatch.setattr(progress, "INTERVAL", 0.0)
    seen: list[tuple[str, dict]] = []
    with progress.listening(lambda stage, fields: seen.append((stage, fields))):
        compiled = prefc.compile_file(EXAMPLES / "garden.pref")
        front = prefc.front(compiled, order="weak*")
        prefc.solve(compiled, weights=200)
    stages = {s for s, _ in seen}
    assert {"exploring the MDP", "building the product", "Pareto front",
            "weighted sums"} <= stages
    fronts = [f for s, f in seen if s == "Pareto front"]
    assert fronts[-1]["vertices"] >= fronts[0]["vertices"] > 0
    # the gap each round reports bounds the distance to the true front; the last is the front's
    gaps = [float(f["gap"]) for f in fronts]
    assert gaps[0] > gaps[-1] and gaps[-1] <= 1e-9
    assert float(fronts[-1]["gap"]) == float(f"{front.front.gap:.2g}")


def test_no_listener_no_output(capsys) -> None:
    progress.report("anything", n=1)
    result = CliRunner().invoke(app, ["solve", str(EXAMPLES / "explicit.pref"), "--front"])
    assert result.exit_code == 0
    assert "Pareto front:" not in result.stderr and "exploring" not in result.stderr
    assert capsys.readouterr().err == ""
