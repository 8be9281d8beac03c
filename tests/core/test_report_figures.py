"""The report's figures show what they claim: every vehicle's path and every point (teams, routes on the
Earth with the origin named), schedules of equal values kept visible, axes named by name and unit.

Each test catches the figure before it is saved and checks its artists against the run's own data.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sensorsched._internal.experiment import run
from sensorsched._internal.report import figures, load_run, sweep_values
from sensorsched._internal.report.figures import axis_label, boxplots, scenario_drawings, sweep_figures
from sensorsched._internal.results import read_resolved
from sensorsched._internal.rundir import RunDirectory
from sensorsched._internal.spec import parse_spec

ROOT = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.filterwarnings("ignore:.*shorter than two cycles")

TWO_LOOPS = {
    "name": "two-small-loops", "seed": 3, "trials": 2,
    "scenario": {
        "path": {"type": "circle", "perimeter": 300.0},
        "footprint": {"type": "camera-rectangle", "along": 20.0, "across": 12.0},
        "vehicles": [{}, {"path": {"type": "polygon",
                                   "waypoints": [[30.0, -40.0], [160.0, -40.0], [160.0, 40.0], [30.0, 40.0]]}}],
        "points": {"explicit": [{"xy": [-47.75, 0.0]}, {"xy": [160.0, 0.0]}, {"xy": [100.0, 40.0]},
                                {"xy": [90.0, -40.0]}]},
        "vehicle": {"v_min": 0.1, "v_max": 20.0}, "overlap": "allow",
    },
    "schedulers": [{"type": "constant", "segments": 60}, {"type": "knockdown", "segments": 60}],
    "objectives": ["spectral-radius"],
    "evaluation": {"duration": 400.0, "window": 200.0},
    "sweep": {"vehicle.v_max": [10.0, 20.0]},
    "executor": "serial",
}


@pytest.fixture
def caught(monkeypatch):
    """The figures the report draws, caught before they are saved (and closed)."""
    got = []

    def keep(fig, out, stem):
        got.append((stem, fig))
        return [Path(out) / f"{stem}.png"]

    monkeypatch.setattr(figures, "_save", keep)
    return got


@pytest.fixture(scope="module")
def two_loops(tmp_path_factory):
    out = tmp_path_factory.mktemp("figs") / "out"
    run(parse_spec(TWO_LOOPS), out=out, progress=False)
    rows, records = load_run(out)
    return out, rows, records, read_resolved(out)["spec"]


def _drawn_xy(ax) -> np.ndarray:
    """Every vertex of the line collections and lines of an axes, (M, 2)."""
    pts = [np.asarray(seg) for c in ax.collections for seg in c.get_segments()]
    pts += [np.column_stack(line.get_data()).astype(float) for line in ax.lines]
    xy = np.vstack([p.reshape(-1, 2) for p in pts if p.size])
    return xy[np.all(np.isfinite(xy), axis=1)]


def test_a_team_drawing_holds_every_vehicle_path_and_every_point(two_loops, caught):
    out, _, records, _ = two_loops
    scenario_drawings(records, RunDirectory.open(out), out)
    stem, fig = caught[0]
    assert stem == "scenario"
    rec = records[0]
    circle_r = 300.0 / (2 * np.pi)
    panels = [ax for ax in fig.axes if ax.get_visible() and ax.get_label() != "<colorbar>" and ax.get_title()]
    assert len(panels) == len(rec.schedules)
    for ax in panels:
        x0, x1 = ax.get_xlim()
        y0, y1 = ax.get_ylim()
        pts = np.array([p.xy for p in rec.points])
        assert np.all((pts[:, 0] > x0) & (pts[:, 0] < x1) & (pts[:, 1] > y0) & (pts[:, 1] < y1))
        # the points are drawn, all four
        marks = [line for line in ax.lines if line.get_marker() == "^"]
        assert len(marks) == 1 and np.allclose(np.column_stack(marks[0].get_data()), pts)
        xy = _drawn_xy(ax)
        # both paths are drawn: points on the circle and on each edge of the rectangle
        on_circle = np.abs(np.hypot(xy[:, 0], xy[:, 1]) - circle_r) < 1e-6
        on_right_edge = (np.abs(xy[:, 0] - 160.0) < 1e-6) & (np.abs(xy[:, 1]) < 40.0)
        on_top_edge = (np.abs(xy[:, 1] - 40.0) < 1e-6) & (xy[:, 0] > 30.0) & (xy[:, 0] < 160.0)
        assert on_circle.sum() > 50 and on_right_edge.any() and on_top_edge.any()
        assert xy[:, 0].max() <= x1 and xy[:, 0].min() >= x0
        # every vehicle marked at its start
        starts = [line for line in ax.lines if line.get_marker() == "o"]
        assert len(starts) == 2


def test_on_the_earth_the_axes_are_metres_from_the_named_origin(tmp_path, caught):
    spec = parse_spec({"name": "geo", "seed": 1, "trials": 1,
                       "scenario": {"path": {"type": "geojson", "file": str(ROOT / "specs/examples/data/field.geojson"),
                                             "feature": "headland-route"},
                                    "footprint": {"type": "disk", "radius": 10.0}, "points": {"from_path": True}},
                       "schedulers": [{"type": "constant", "segments": 100}], "objectives": ["spectral-radius"],
                       "evaluation": {"duration": 300.0, "window": 100.0}, "executor": "serial"})
    out = tmp_path / "out"
    run(spec, out=out, progress=False)
    _, records = load_run(out)
    scenario_drawings(records, RunDirectory.open(out), out)
    _, fig = caught[0]
    ax = fig.axes[0]
    assert ax.get_xlabel() == "east (m)" and ax.get_ylabel() == "north (m)"
    title = fig.legends[0].get_title().get_text()
    # the route's first vertex, the default origin (from the file)
    assert "52.48652\N{DEGREE SIGN} N, 5.52618\N{DEGREE SIGN} E" in title and "(0, 0)" in title


def test_axes_are_named_by_name_and_unit():
    assert axis_label("team.count") == "vehicles in the team"
    assert axis_label("scenario.team.count") == "vehicles in the team"
    assert axis_label("vehicle.v_max") == "top speed v_max (m/s)"
    assert axis_label("vehicle.a_lat") == "lateral-acceleration limit a_lat (m/s^2)"
    assert axis_label("schedulers[1].segments") == "segments"
    assert axis_label("path.perimeter") == "path length (m)"


def test_equal_schedules_stay_visible_in_the_sweep_figure(two_loops, caught):
    out, rows, _, spec = two_loops
    # make knockdown's values exactly constant's: the two lines would coincide
    same = [dict(r, scheduler="knockdown") if r["scheduler"] == "constant" else r for r in rows
            if r["scheduler"] == "constant"] + [r for r in rows if r["scheduler"] == "constant"]
    sweep_figures(same, sweep_values(spec), out)
    _, fig = caught[0]
    ax = fig.axes[0]
    assert ax.get_xlabel() == "top speed v_max (m/s)"
    lines = [line for line in ax.lines if line.get_label() in ("constant", "knockdown")]
    assert len(lines) == 2
    (xa, ya), (xb, yb) = (line.get_data() for line in lines)
    assert np.allclose(ya, yb)  # equal values ...
    gap = np.abs(np.asarray(xa) - np.asarray(xb))
    assert np.all(gap > 0.01 * (20.0 - 10.0))  # ... drawn apart, by more than a marker's width at 300 dpi
    assert np.all(np.abs(np.asarray(xa) - np.array([10.0, 20.0])) < 0.05 * 10)  # still at their sweep value


def test_a_box_of_equal_values_shows_in_the_schedules_colour(two_loops, caught):
    out, rows, _, _ = two_loops
    flat = [dict(r, value=5.0) for r in rows if r.get("objective") == "spectral-radius"]
    boxplots(flat, {}, out)
    _, fig = caught[0]
    ax = fig.axes[0]
    assert ax.get_xlabel() == "top speed v_max (m/s)"
    diamonds = [line for line in ax.lines if line.get_marker() == "D"]
    n_boxes = 2 * 2  # two sweep points, two schedules
    assert len(diamonds) == n_boxes
    for d in diamonds:
        assert d.get_ydata()[0] == 5.0 and d.get_zorder() > 2  # above the box and the reference line
    colours = {tuple(np.round(d.get_color(), 3)) for d in diamonds}
    assert len(colours) == 2  # one per schedule


def test_the_counts_of_unbounded_values_stand_below_the_panels_title(two_loops, caught):
    """A box panel counts its unbounded values above the axes ("12 inf, 3 -inf", turned upright); the title
    stands above the tallest count instead of across it."""
    out, rows, _, _ = two_loops
    rows = [dict(r) for r in rows if r.get("objective") == "spectral-radius"]
    seen: dict[str, int] = {}
    for r in rows:  # in each sweep point's knockdown box: its first value unbounded below, its second above
        if r["scheduler"] == "knockdown":
            k = seen[r["sweep"]] = seen.get(r["sweep"], 0) + 1
            r["value"] = {1: -np.inf, 2: np.inf}.get(k, r["value"])
    boxplots(rows, {}, out)
    _, fig = caught[0]
    ax = fig.axes[0]
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    counts = [t for t in ax.texts if t.get_text().endswith("inf")]
    assert counts and any("-inf" in t.get_text() and ", " in t.get_text() for t in counts)
    top = max(t.get_window_extent(renderer).y1 for t in counts)
    assert ax.title.get_window_extent(renderer).y0 >= top
