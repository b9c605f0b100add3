"""Front plots: the 2-D boundary is the exact upper-right hull of the projected vertices (no
vertex above it, whatever the axis ranges), axes are named by their goal sets, and 2- and
3-objective fronts render."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from prefc.cli import app
from prefc.cli.plot import under_boundary, upper_right_2d
from tests.conftest import EXAMPLES

pytest.importorskip("matplotlib")

coords = st.floats(0, 1, allow_nan=False).map(lambda x: round(x, 3))


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(coords, coords), min_size=1, max_size=15),
       st.sampled_from([1.0, 1e-5, 1e4]))
def test_boundary_is_the_exact_upper_right_hull(points, scale) -> None:
    pts = np.array(points) * np.array([scale, 1.0])
    b = upper_right_2d(pts)
    assert under_boundary(pts, b)  # no vertex above the drawn boundary
    assert all((pts == p).all(axis=1).any() for p in b)  # drawn only through vertices
    assert (np.diff(b[:, 0]) > 0).all() and (np.diff(b[:, 1]) < 0).all()  # a convex chain
    cross = [(q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])
             for p, q, r in zip(b, b[1:], b[2:], strict=False)]
    assert all(c < 0 for c in cross)  # strictly convex: no redundant point


@pytest.mark.parametrize(("spec", "k"), [("small/fan.pref", 2), ("explicit.pref", 3)])
def test_front_plots_render_with_goal_set_axes(spec: str, k: int, tmp_path: Path) -> None:
    out = tmp_path / "front.svg"
    result = CliRunner().invoke(app, ["solve", str(EXAMPLES / spec), "--front", "--plot",
                                      str(out)])
    assert result.exit_code == 0, result.output
    assert f"drawn in {out}" in result.stderr
    svg = out.read_text(encoding="utf-8")
    assert "P({" in svg and ">Z1<" not in svg  # axes named by goal sets
    png = tmp_path / "front.png"
    assert CliRunner().invoke(app, ["solve", str(EXAMPLES / spec), "--front", "--plot",
                                    str(png)]).exit_code == 0
    assert png.stat().st_size > 10_000


def test_front_table_prints_enough_digits_to_tell_vertices_apart() -> None:
    from prefc.cli.render import distinct_digits

    close = np.array([[0.1234561, 0.9], [0.1234569, 0.9], [0.5, 0.5]])
    d = distinct_digits(close)
    shown = {tuple(f"{x:.{d}f}" for x in row) for row in close}
    fewer = {tuple(f"{x:.{d - 1}f}" for x in row) for row in close}
    assert d == 6 and len(shown) == 3 and len(fewer) == 2
    assert distinct_digits(np.array([[0.25, 0.5], [0.5, 0.25]])) == 4


def test_the_3d_view_looks_at_the_front_face_on() -> None:
    from prefc.cli.plot import facing_view

    tri = [np.eye(3)]  # the plane x + y + z = 1
    elev, azim = facing_view(tri, np.full((1, 3), 1 / np.sqrt(3)), np.ones(3))
    assert elev == pytest.approx(np.degrees(np.arcsin(1 / np.sqrt(3))))
    assert azim == pytest.approx(45)
    # in a box whose z axis spans 10× less the plane stands steep: it is seen almost level
    elev, azim = facing_view(tri, np.full((1, 3), 1 / np.sqrt(3)), np.array([1.0, 1.0, 0.1]))
    assert elev < 5 and azim == pytest.approx(45)
    assert facing_view([], np.zeros((0, 3)), np.ones(3)) == (30.0, -60.0)
