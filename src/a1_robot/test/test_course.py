"""Courses: shipped files hold the paper's values, stones sit as documented, bad files fail."""

import re
from pathlib import Path

import numpy as np
import pytest
import yaml

from a1_robot.course import (
    DEFAULT_MARGIN_M,
    Course,
    CourseError,
    course_from_mapping,
    load_course,
    resolve_course_path,
    shipped_course_paths,
)
from a1_robot.urdf import foot_collision_radius_m

CASE_I_DISTANCES_M = (0.67, 0.78, 0.71, 0.79, 0.63, 0.77, 0.70, 0.86, 0.67, 0.80)
CASE_II_HEIGHTS_M = (-0.04, 0.0, 0.05, 0.03, 0.0, -0.06, 0.04, 0.0, -0.05, 0.0)
FOOT_SPAN_M = 0.361


def write_course(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "bad_course.yaml"
    path.write_text(text)
    return path


def test_shipped_courses_are_the_papers():
    names = {p.stem for p in shipped_course_paths()}
    assert {"case1", "case2", "case3", "experiment_box"} <= names
    case1 = load_course(resolve_course_path("case1"))
    case2 = load_course(resolve_course_path("case2"))
    case3 = load_course(resolve_course_path("case3.yaml"))
    box = load_course(resolve_course_path("experiment_box"))
    assert case1.distances_m == CASE_I_DISTANCES_M
    assert case1.heights_m == (0.0,) * 10 and case1.payload_kg == 0.0
    assert case2.distances_m == CASE_I_DISTANCES_M and case2.heights_m == CASE_II_HEIGHTS_M
    assert case3.distances_m == CASE_I_DISTANCES_M and case3.payload_kg == 2.0
    assert case3.heights_m == (0.0,) * 10
    assert box.distances_m == (0.6,) and box.front_box_height_m == 0.05 and box.flat_ground
    for course in (case1, case2, case3):
        assert course.front_box_height_m == 0.0 and not course.flat_ground
        assert course.margin_m == DEFAULT_MARGIN_M


def test_stones_follow_the_course():
    course = load_course(resolve_course_path("case2"))
    stones = course.stones(FOOT_SPAN_M)
    assert len(stones) == course.num_jumps + 1
    assert stones[0].center_x_m == 0.0 and stones[0].top_z_m == 0.0
    diameter = 2.0 * foot_collision_radius_m()
    for i, stone in enumerate(stones):
        assert stone.index == i
        assert stone.length_m == pytest.approx(FOOT_SPAN_M + diameter + 2.0 * DEFAULT_MARGIN_M)
        assert stone.front_foothold_x_m == pytest.approx(stone.center_x_m + FOOT_SPAN_M / 2)
        assert stone.rear_foothold_x_m == pytest.approx(stone.center_x_m - FOOT_SPAN_M / 2)
        # the feet (spheres) plus the margin fit on the top at both ends
        assert stone.x_max_m - (stone.front_foothold_x_m + diameter / 2) == pytest.approx(
            DEFAULT_MARGIN_M
        )
        assert (stone.rear_foothold_x_m - diameter / 2) - stone.x_min_m == pytest.approx(
            DEFAULT_MARGIN_M
        )
    for i, d in enumerate(CASE_I_DISTANCES_M):
        assert stones[i + 1].center_x_m - stones[i].center_x_m == pytest.approx(d)
        assert stones[i + 1].top_z_m == CASE_II_HEIGHTS_M[i]
    np.testing.assert_allclose(
        course.stone_centers_x_m(), [s.center_x_m for s in stones], atol=1e-12
    )
    assert stones[3].covers_xy(stones[3].front_foothold_x_m, 0.13)
    assert not stones[3].covers_xy(stones[3].x_max_m + 0.01, 0.0)


def test_controller_view_hides_heights_payload_and_box():
    course = load_course(resolve_course_path("case2"))
    view = course.controller_view()
    assert view.distances_m == course.distances_m
    for hidden in ("heights_m", "payload_kg", "front_box_height_m", "flat_ground"):
        assert not hasattr(view, hidden)
    front, rear = view.footholds_x_m(FOOT_SPAN_M)
    stones = course.stones(FOOT_SPAN_M)
    np.testing.assert_allclose(front, [s.front_foothold_x_m for s in stones], atol=1e-12)
    np.testing.assert_allclose(rear, [s.rear_foothold_x_m for s in stones], atol=1e-12)


def test_defaults_and_name_from_stem(tmp_path):
    path = tmp_path / "short.yaml"
    path.write_text("distances_m: [0.7, 0.8]\n")
    course = load_course(path)
    assert course.name == "short" and course.path == path
    assert course.heights_m == (0.0, 0.0) and course.payload_kg == 0.0
    assert course.margin_m == DEFAULT_MARGIN_M and not course.flat_ground
    assert course.landing_tolerance_m == 0.0  # none: the stone decides


def test_overlapping_stones_are_refused():
    course = course_from_mapping({"distances_m": [0.7, 0.45]}, source="mem.yaml")
    with pytest.raises(CourseError, match=r"mem\.yaml: key 'distances_m\[1\]'.*overlap"):
        course.stones(FOOT_SPAN_M)


@pytest.mark.parametrize(
    ("text", "key", "problem"),
    [
        ("distances_m: [0.7]\nheigths_m: [0.0]\n", "heigths_m", r"unknown key \(known: name, "),
        ("distances_m: [0.7, 0.8]\nheights_m: [0.0]\n", "heights_m", "wrong length"),
        ("distances_m: []\n", "distances_m", "at least 1 number"),
        ("distances_m: [0.7, -0.8]\n", r"distances_m\[1\]", "must be > 0.0, got -0.8"),
        ("distances_m: [0.7, 0.0]\n", r"distances_m\[1\]", "must be > 0.0, got 0.0"),
        ("distances_m: [0.7, abc]\n", r"distances_m\[1\]", "must be a finite number, got 'abc'"),
        ("distances_m: [0.7, true]\n", r"distances_m\[1\]", "must be a finite number, got True"),
        ("distances_m: 0.7\n", "distances_m", "must be a list"),
        ("distances_m: [0.7, .nan]\n", r"distances_m\[1\]", "must be a finite number, got nan"),
        ("distances_m: [70]\n", r"distances_m\[0\]", "must be <= 3.0, got 70.0"),
        ("distances_m: [0.7]\nheights_m: [x]\n", r"heights_m\[0\]", "must be a finite number"),
        ("distances_m: [0.7]\nheights_m: [5]\n", r"heights_m\[0\]", "must be <= 0.5, got 5.0"),
        ("distances_m: [0.7]\npayload_kg: 7\n", "payload_kg", "must be <= 5.0, got 7.0"),
        ("distances_m: [0.7]\npayload_kg: -1\n", "payload_kg", "must be >= 0.0, got -1.0"),
        ("distances_m: [0.7]\npayload_kg: two\n", "payload_kg", "must be a finite number"),
        ("distances_m: [0.7]\nmargin_m: -0.01\n", "margin_m", "must be >= 0.0"),
        ("distances_m: [0.7]\nfront_box_height_m: -0.05\n", "front_box_height_m", "must be >= 0.0"),
        ("distances_m: [0.7]\nstone_width_m: 0\n", "stone_width_m", "must be > 0.0"),
        ("distances_m: [0.7]\nflat_ground: yes please\n", "flat_ground", "true or false"),
        ("distances_m: [0.7]\nlanding_tolerance_m: -0.03\n", "landing_tolerance_m",
         "must be >= 0.0"),
        ("distances_m: [0.7]\nheights_m: [0.1]\nflat_ground: true\n", "heights_m", "all be 0"),
        ("heights_m: [0.0]\n", "distances_m", "missing"),
        ("distances_m: [0.7]\nname: 3\n", "name", "non-empty string"),
    ],
)
def test_malformed_course_names_file_key_and_problem(tmp_path, text, key, problem):
    path = write_course(tmp_path, text)
    expected = rf"^{re.escape(str(path))}: key '{key}': .*{problem}"
    with pytest.raises(CourseError, match=expected):
        load_course(path)


def test_unreadable_or_non_mapping_course(tmp_path):
    with pytest.raises(CourseError, match=r"missing\.yaml: cannot read"):
        load_course(tmp_path / "missing.yaml")
    path = write_course(tmp_path, "- 0.7\n- 0.8\n")
    with pytest.raises(CourseError, match=rf"^{re.escape(str(path))}: must be a YAML mapping"):
        load_course(path)
    path = write_course(tmp_path, "distances_m: [0.7\n")
    with pytest.raises(CourseError, match=rf"^{re.escape(str(path))}: cannot read course"):
        load_course(path)
    with pytest.raises(CourseError, match="no such course") as info:
        resolve_course_path("no_such_course_here")
    assert "shipped courses: case1, case2, case3, experiment_box" in str(info.value)


def test_course_error_is_a_value_error():
    assert issubclass(CourseError, ValueError)


def test_course_round_trips_through_yaml(tmp_path):
    original = course_from_mapping(
        {"distances_m": [0.65, 0.9], "heights_m": [0.02, -0.03], "payload_kg": 1.5},
        source="mem.yaml",
        default_name="rt",
    )
    path = tmp_path / "rt.yaml"
    path.write_text(
        yaml.safe_dump(
            {
                "distances_m": list(original.distances_m),
                "heights_m": list(original.heights_m),
                "payload_kg": original.payload_kg,
            }
        )
    )
    assert load_course(path) == Course(
        name="rt",
        distances_m=original.distances_m,
        heights_m=original.heights_m,
        payload_kg=1.5,
    )


def test_a_key_given_twice_is_refused_naming_file_key_and_line(tmp_path):
    path = write_course(tmp_path, "distances_m: [0.7]\npayload_kg: 1.0\ndistances_m: [0.8]\n")
    with pytest.raises(CourseError) as info:
        load_course(path)
    assert str(info.value) == (f"{path}: cannot read course: line 3: key 'distances_m' given "
                               "twice (first at line 1)")
