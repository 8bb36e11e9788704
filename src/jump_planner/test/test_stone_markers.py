"""The node's reading of ``/terrain/stones``: x only, footholds by the course's rule."""

import numpy as np
import pytest

from a1_robot.course import course_from_mapping
from a1_robot.robot_config import load_robot_config

SPAN = load_robot_config().foot_span_m


def markers_of(stones, shuffle=False):
    from visualization_msgs.msg import Marker, MarkerArray

    out = MarkerArray()
    for stone in stones:
        m = Marker(type=Marker.CUBE, action=Marker.ADD, id=stone.index)
        m.pose.position.x = stone.center_x_m
        m.pose.position.z = stone.top_z_m - 0.5
        out.markers.append(m)
    out.markers.append(Marker(type=Marker.TEXT_VIEW_FACING, action=Marker.ADD, id=99))
    if shuffle:
        out.markers.reverse()
    return out


@pytest.mark.parametrize("shuffle", [False, True])
def test_footholds_from_markers_are_the_stones_footholds(shuffle):
    from jump_planner.gait_library_node import footholds_from_markers

    course = course_from_mapping({"distances_m": [0.67, 0.78, 0.71],
                                  "heights_m": [-0.04, 0.05, 0.03]}, "test")
    stones = course.stones(SPAN)
    front, rear = footholds_from_markers(markers_of(stones, shuffle), SPAN)
    np.testing.assert_allclose(front, [s.front_foothold_x_m for s in stones], atol=1e-12)
    np.testing.assert_allclose(rear, [s.rear_foothold_x_m for s in stones], atol=1e-12)
    # Shifted along x, the footholds shift with the stones.
    shifted = markers_of(stones)
    for m in shifted.markers:
        m.pose.position.x += 2.5
    front2, _ = footholds_from_markers(shifted, SPAN)
    np.testing.assert_allclose(front2, front + 2.5, atol=1e-12)


def test_no_stones_gives_empty_footholds():
    from visualization_msgs.msg import MarkerArray

    from jump_planner.gait_library_node import footholds_from_markers

    front, rear = footholds_from_markers(MarkerArray(), SPAN)
    assert front.size == rear.size == 0
