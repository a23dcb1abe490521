"""`shapeparam plot` on a 3D case: no text is drawn on top of other text.

The figure is rendered and the window extents of the parameter names, the tick labels, the axis
labels and the titles are compared: parameter names must not overlap each other, any tick label
or axis label; the tick labels of one axis must not overlap each other.
"""

from __future__ import annotations

import itertools
import shutil
from pathlib import Path

import pytest
from _support import FigureCapture
from matplotlib.text import Annotation, Text

from shapeparam.cli import main
from shapeparam.wing.baseline import straight_wing, write_surface

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "cases"

PILOTS = "".join(
    f"""
[[parameter]]
name = "pilot-{k}"
kind = "pilot-point"
components = "z"
station = {station}
side = "upper"
plane = {{ origin = [0.25, {y}, 0.0], normal = [0.0, 1.0, 0.0] }}
"""
    for k, (station, y) in enumerate(
        [(0.2, 0.75), (0.6, 0.75), (0.3, 1.5), (0.7, 1.5), (0.5, 2.25)]
    )
)


def _render(capture, name):
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    fig = capture.figures[name]
    canvas = FigureCanvasAgg(fig)  # the saved figure was closed: draw it again, off screen
    canvas.draw()
    return fig, canvas.get_renderer()


def _axis_boxes(axis, renderer):
    """Tick-label and axis-label extents of one axis.

    A 3D axis places its labels for every edge it is drawn on only while it draws, so its
    extents are read the way its own ``get_tightbbox`` reads them, one drawn position at a time.
    """
    ticks, label = [], None
    if hasattr(axis, "_update_all_positions"):  # mplot3d
        for drawn in axis._update_all_positions():
            if drawn.ticks is not None:
                texts = [t.label1.get_text() for t in drawn.ticks]
                for bbs in axis._get_ticklabel_bboxes(drawn.ticks, renderer):
                    ticks += [(t, b) for t, b in zip(texts, bbs) if t]
            if drawn.label is not None and drawn.label.get_text():
                label = (drawn.label.get_text(), drawn.label.get_window_extent(renderer))
    else:
        ticks = [
            (lab.get_text(), lab.get_window_extent(renderer))
            for lab in axis.get_majorticklabels()
            if lab.get_visible() and lab.get_text()
        ]
        if axis.label.get_text():
            label = (axis.label.get_text(), axis.label.get_window_extent(renderer))
    return ticks, label


def _boxes(fig, renderer):
    names, ticks, others = [], [], []
    for ax in fig.axes:
        for t in ax.texts:
            if isinstance(t, Annotation) and t.get_text():
                names.append((t.get_text(), Text.get_window_extent(t, renderer)))
        for a in "xyz":
            if not hasattr(ax, f"{a}axis"):
                continue
            labels, label = _axis_boxes(getattr(ax, f"{a}axis"), renderer)
            ticks.append(labels)
            if label is not None:
                others.append(label)
        if ax.get_title():
            others.append((ax.get_title(), ax.title.get_window_extent(renderer)))
    return names, ticks, others


def _check_no_overlap(fig, renderer, expected_names):
    names, ticks, others = _boxes(fig, renderer)
    for labels in ticks:
        for (a, ba), (b, bb) in itertools.combinations(labels, 2):
            assert not ba.overlaps(bb), f"tick labels {a!r} and {b!r} overlap"
    assert sorted({n for n, _ in names}) == sorted(expected_names)
    assert len(names) == 2 * len(expected_names)  # one per view
    for (a, ba), (b, bb) in itertools.combinations(names, 2):
        assert not ba.overlaps(bb), f"parameter names {a!r} and {b!r} overlap"
    flat = [t for labels in ticks for t in labels] + others
    for (a, ba), (b, bb) in itertools.product(names, flat):
        assert not ba.overlaps(bb), f"parameter name {a!r} overlaps the text {b!r}"
    # every name is inside the picture
    width, height = fig.canvas.get_width_height()
    for name, box in names:
        assert box.x0 >= 0 and box.y0 >= 0 and box.x1 <= width and box.y1 <= height, name


@pytest.fixture
def wing_case(tmp_path):
    for name in ("wing.toml", "wing.stl"):
        shutil.copy(EXAMPLES / name, tmp_path / name)
    return tmp_path / "wing.toml"


def test_the_shipped_wing_example_has_no_overlapping_text(wing_case, monkeypatch, capsys):
    capture = FigureCapture(monkeypatch)
    png = wing_case.with_name("wing.png")
    assert main(["plot", str(wing_case), "--set", "tip.tz=0.3", "-o", str(png)]) == 0
    fig, renderer = _render(capture, "wing.png")
    # the volume reads every vertex: named in the legend, not marked
    _check_no_overlap(fig, renderer, ["root", "tip", "leading-edge", "trailing-edge"])
    legend = [t.get_text() for leg in fig.legends for t in leg.get_texts()]
    assert "also: volume" in legend and "baseline" in legend
    # each leader line ends at its parameter's vertices (their mean, projected with the view)
    from mpl_toolkits.mplot3d import proj3d

    from shapeparam.case import load_case

    case = load_case(wing_case)
    case.set({"tip.tz": 0.3})
    points = case.solve().points
    verts = {p.name: p.vertices for p in case.model.parameters}
    for ax in fig.axes[:2]:
        for ann in ax.texts:
            anchor = points[verts[ann.get_text()]].mean(axis=0)
            x, y, _ = proj3d.proj_transform(*anchor, ax.get_proj())
            assert ann.xy == pytest.approx((x, y), abs=1e-9)


def test_many_pilot_points_and_a_sensitivity_field(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    write_surface(straight_wing(n_span=9, n_chord=24, semispan=3.0), "wing.stl")
    text = (EXAMPLES / "wing.toml").read_text().split('[[parameter]]\nname = "volume"')[0]
    Path("many.toml").write_text(text + PILOTS)
    capture = FigureCapture(monkeypatch)
    args = ["plot", "many.toml", "--set", "tip.ry=0.08", "--sensitivity", "tip.ry", "-o", "m.png"]
    assert main(args) == 0
    fig, renderer = _render(capture, "m.png")
    expected = ["root", "tip", "leading-edge", "trailing-edge"] + [f"pilot-{k}" for k in range(5)]
    _check_no_overlap(fig, renderer, expected)
