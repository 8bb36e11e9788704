"""The gait plots: the stones drawn are the course module's, and every PNG is written."""

from pathlib import Path

import matplotlib.image
import numpy as np
import pytest

from a1_robot.course import DEFAULT_MARGIN_M, stone_top_length_m
from a1_robot.robot_config import load_robot_config
from jump_planner.gait_file import load_gait
from jump_planner.gait_plots import plot_gait, stones_in_view

GAITS_DIR = Path(__file__).resolve().parents[3] / "gaits"
SPAN = load_robot_config().foot_span_m


@pytest.mark.parametrize(("kind", "count"), [("periodic", 2), ("start", 2), ("stop", 1)])
def test_stones_in_view_follow_the_course_geometry(kind, count):
    gait = load_gait(GAITS_DIR / f"{kind}_D0.70.npz")
    stones = stones_in_view(gait)
    assert len(stones) == count
    first = stones[0]
    assert first.front_foothold_x_m == pytest.approx(0.0, abs=1e-12)
    assert first.rear_foothold_x_m == pytest.approx(-SPAN)
    assert first.length_m == pytest.approx(stone_top_length_m(SPAN, DEFAULT_MARGIN_M))
    assert first.top_z_m == 0.0
    # The stone holds the feet with the margin beyond each foot sphere.
    radius = gait.meta["foot_radius_m"]
    assert first.x_max_m == pytest.approx(radius + DEFAULT_MARGIN_M)
    assert first.x_min_m == pytest.approx(-SPAN - radius - DEFAULT_MARGIN_M)
    if count == 2:
        assert stones[1].front_foothold_x_m == pytest.approx(0.7)
    wide = stones_in_view(gait, margin_m=0.1)[0]
    assert wide.length_m == pytest.approx(first.length_m + 0.1)


def test_plot_gait_writes_four_pngs(tmp_path):
    gait = load_gait(GAITS_DIR / "start_D0.60.npz")
    paths = plot_gait(gait, tmp_path)
    assert [p.name for p in paths] == [f"start_D0.60_{what}.png" for what in
                                       ("joints", "torques", "forces", "sticks")]
    for path in paths:
        data = path.read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
    assert np.all([p.parent == tmp_path for p in paths])


@pytest.mark.parametrize("kind", ["start", "stop"])
def test_the_stick_figures_fill_the_png_without_blank_sides(tmp_path, kind):
    # The equal aspect leaves the axes narrower than the figure; the PNG is cropped to them.
    paths = plot_gait(load_gait(GAITS_DIR / f"{kind}_D0.70.npz"), tmp_path)
    pixels = matplotlib.image.imread(paths[-1])[:, :, :3]
    drawn = np.flatnonzero((pixels < 0.95).any(axis=(0, 2)))  # columns with anything on them
    width = pixels.shape[1]
    assert drawn[0] < 0.05 * width and drawn[-1] > 0.95 * width, (drawn[0], drawn[-1], width)
