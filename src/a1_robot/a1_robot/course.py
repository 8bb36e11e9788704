"""Stepping-stone courses: ``config/courses/*.yaml``, validated on load, and the stones they make.

A course file is a YAML mapping::

    name: case2                 # optional, default: the file's stem
    description: "..."          # optional free text
    distances_m: [0.67, ...]    # required: one per jump, centre-to-centre distance D from the
                                #   stone the robot stands on to the next one
    heights_m: [-0.04, ...]     # optional, one per jump: top height of each landing stone
                                #   relative to the first stone (default all 0)
    payload_kg: 2.0             # optional, default 0: a load on the trunk
    front_box_height_m: 0.05    # optional, default 0: a box under the front feet, first stone
    margin_m: 0.05              # optional, default 0.05: stone top beyond the feet, each end
    stone_width_m: 0.5          # optional, default 0.5: stone top size across (y)
    flat_ground: false          # optional, default false: see below
    landing_tolerance_m: 0.03   # optional, default 0 (none): a jump also fails if a foot lands
                                #   further than this in x from its foothold

Geometry (world frame, x forward, z up, metres): stone 0 is the start stone, centred at x = 0
with its top at z = 0; stone ``i + 1`` is centred ``distances_m[i]`` ahead of stone ``i`` with its
top at ``heights_m[i]``. A stone's top holds the rear and front foot pair: its length is the foot
span ``d`` plus one foot diameter plus ``margin_m`` at each end; the footholds (foot-sphere
centres in x) are at the centre +- d / 2. Gaps between stones are deep.

``flat_ground: true`` models the paper's hardware experiment (a jump from flat ground): the
simulator's floor is at the start stone's top height and no stone columns are built; the stones
remain the target regions on that floor (where the feet start and must land), so every landing
stone must be at height 0.

Heights, payload and the box are unknown to the controllers: they get a
:class:`ControllerCourse` from :meth:`Course.controller_view`, which holds only the distances.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from a1_robot.config_paths import config_dir
from a1_robot.settings import read_settings, setting
from a1_robot.urdf import foot_collision_radius_m
from a1_robot.yaml_checks import load_yaml_file

COURSES_SUBDIR = "courses"
DEFAULT_MARGIN_M = 0.05
DEFAULT_STONE_WIDTH_M = 0.5
"""Wide enough that the feet (0.262 m apart across) have ~0.1 m to spare on each side."""
MAX_DISTANCE_M = 3.0
MAX_ABS_HEIGHT_M = 0.5
PAYLOAD_RANGE_KG = (0.0, 5.0)
FRONT_BOX_HEIGHT_RANGE_M = (0.0, 0.15)
MAX_MARGIN_M = 0.5
MAX_STONE_WIDTH_M = 5.0
MAX_LANDING_TOLERANCE_M = 0.5


class CourseError(ValueError):
    """A malformed course; the message names the file, the key and the problem."""


@dataclass(frozen=True)
class Stone:
    """One stepping stone's top (world frame, metres).

    Attributes:
        index: 0 for the start stone, ``i + 1`` for the landing stone of jump ``i``.
        center_x_m: x of the top's centre (y is 0).
        top_z_m: z of the top surface.
        length_m: top size along x.
        width_m: top size along y.
        front_foothold_x_m: x where the front feet's centres stand.
        rear_foothold_x_m: x where the rear feet's centres stand.
    """

    index: int
    center_x_m: float
    top_z_m: float
    length_m: float
    width_m: float
    front_foothold_x_m: float
    rear_foothold_x_m: float

    @property
    def x_min_m(self) -> float:
        """Rear edge of the top."""
        return self.center_x_m - 0.5 * self.length_m

    @property
    def x_max_m(self) -> float:
        """Front edge of the top."""
        return self.center_x_m + 0.5 * self.length_m

    def covers_xy(self, x_m: float, y_m: float) -> bool:
        """Return whether the point ``(x, y)`` lies above the stone's top (edges included)."""
        return (
            abs(x_m - self.center_x_m) <= 0.5 * self.length_m
            and abs(y_m) <= 0.5 * self.width_m
        )


def stone_top_length_m(foot_span_m: float, margin_m: float) -> float:
    """Return the top length holding both foot pairs: ``d + foot diameter + 2 * margin``."""
    return foot_span_m + 2.0 * foot_collision_radius_m() + 2.0 * margin_m


def _centers_x_m(distances_m: tuple[float, ...]) -> np.ndarray:
    return np.concatenate(([0.0], np.cumsum(distances_m)))


@dataclass(frozen=True)
class ControllerCourse:
    """What a controller may know about a course: stone positions along x, nothing else.

    Attributes:
        name: the course's name.
        distances_m: centre-to-centre distance of each jump.
    """

    name: str
    distances_m: tuple[float, ...]

    def stone_centers_x_m(self) -> np.ndarray:
        """Return the (n_jumps + 1,) stone centres' x, the start stone at 0."""
        return _centers_x_m(self.distances_m)

    def footholds_x_m(self, foot_span_m: float) -> tuple[np.ndarray, np.ndarray]:
        """Return ``(front_x, rear_x)``, each (n_jumps + 1,), the footholds on every stone."""
        centers = self.stone_centers_x_m()
        return centers + 0.5 * foot_span_m, centers - 0.5 * foot_span_m


@dataclass(frozen=True)
class Course:
    """A validated course (see the module docstring for the meaning of each field)."""

    name: str = setting(min_length=1)
    distances_m: tuple[float, ...] = setting(gt=0.0, le=MAX_DISTANCE_M, min_length=1)
    heights_m: tuple[float, ...] = setting(ge=-MAX_ABS_HEIGHT_M, le=MAX_ABS_HEIGHT_M)
    payload_kg: float = setting(default=0.0, ge=PAYLOAD_RANGE_KG[0], le=PAYLOAD_RANGE_KG[1])
    front_box_height_m: float = setting(default=0.0, ge=FRONT_BOX_HEIGHT_RANGE_M[0],
                                        le=FRONT_BOX_HEIGHT_RANGE_M[1])
    margin_m: float = setting(default=DEFAULT_MARGIN_M, ge=0.0, le=MAX_MARGIN_M)
    stone_width_m: float = setting(default=DEFAULT_STONE_WIDTH_M, gt=0.0, le=MAX_STONE_WIDTH_M)
    flat_ground: bool = setting(default=False)
    landing_tolerance_m: float = setting(default=0.0, ge=0.0, le=MAX_LANDING_TOLERANCE_M)
    path: Path | None = field(default=None, compare=False)
    description: str = setting(default="", compare=False)

    def setting_problems(self) -> Iterator[tuple[str, str]]:
        """One height per jump, all 0 on flat ground (:mod:`a1_robot.settings`)."""
        if len(self.heights_m) != len(self.distances_m):
            yield "heights_m", (f"wrong length: {len(self.heights_m)} heights for "
                                f"{len(self.distances_m)} jumps (one per entry of distances_m)")
        if self.flat_ground and any(h != 0.0 for h in self.heights_m):
            yield "heights_m", "must all be 0 with flat_ground: true"

    @property
    def num_jumps(self) -> int:
        """Number of jumps (stones minus one)."""
        return len(self.distances_m)

    @property
    def source(self) -> str:
        """The file it came from, or ``<course NAME>`` if built in code (for messages)."""
        return str(self.path) if self.path is not None else f"<course {self.name}>"

    def stone_centers_x_m(self) -> np.ndarray:
        """Return the (n_jumps + 1,) stone centres' x, the start stone at 0."""
        return _centers_x_m(self.distances_m)

    def stones(self, foot_span_m: float) -> tuple[Stone, ...]:
        """Return the course's stones for a robot whose footholds are ``foot_span_m`` apart.

        Raises:
            CourseError: if ``foot_span_m`` is not positive or two consecutive stones' tops
                would overlap (a distance shorter than a stone).
        """
        if not foot_span_m > 0.0:
            raise CourseError(f"{self.source}: foot span {foot_span_m} m must be positive")
        length = stone_top_length_m(foot_span_m, self.margin_m)
        tops = (0.0, *self.heights_m)
        stones = tuple(
            Stone(
                index=i,
                center_x_m=float(cx),
                top_z_m=float(tops[i]),
                length_m=length,
                width_m=self.stone_width_m,
                front_foothold_x_m=float(cx) + 0.5 * foot_span_m,
                rear_foothold_x_m=float(cx) - 0.5 * foot_span_m,
            )
            for i, cx in enumerate(self.stone_centers_x_m())
        )
        for i, distance in enumerate(self.distances_m):
            if distance <= length:
                raise CourseError(
                    f"{self.source}: key 'distances_m[{i}]': {distance} m is not longer than a "
                    f"stone ({length:.3f} m for foot span {foot_span_m} m): stones would overlap"
                )
        return stones

    def controller_view(self) -> ControllerCourse:
        """Return the part of the course a controller may read (no heights, payload, box)."""
        return ControllerCourse(name=self.name, distances_m=self.distances_m)


def course_from_mapping(raw: Any, source: str, default_name: str = "course") -> Course:
    """Validate a course given as a parsed YAML mapping and return it.

    Args:
        raw: the parsed document.
        source: where it came from (a file path), named in every error message.
        default_name: the name if the mapping has none.

    Raises:
        CourseError: unknown key, missing ``distances_m``, wrong length, non-number,
            a distance not > 0, a value out of its bounds (the module's ``*_RANGE``/``MAX_*``).
    """
    if isinstance(raw, dict):  # the defaults that depend on the file: all stones at 0
        distances = raw.get("distances_m")
        raw = {"name": default_name,
               "heights_m": [0.0] * len(distances) if isinstance(distances, list) else [],
               **raw}
    path = Path(source) if source and not source.startswith("<") else None
    return read_settings(Course, raw, source, CourseError, path=path)


def load_course(path: str | Path) -> Course:
    """Load and validate a course file.

    Raises:
        CourseError: the file cannot be read or parsed, or it is malformed (the message names
            the file, the key and the problem).
    """
    path = Path(path)
    raw = load_yaml_file(path, CourseError, "course")
    return course_from_mapping(raw, source=str(path), default_name=path.stem)


def resolve_course_path(name_or_path: str | Path) -> Path:
    """Return the course file for a path, or for a bare name in ``config/courses/``.

    ``"case1"`` and ``"case1.yaml"`` both name ``<config dir>/courses/case1.yaml`` when no such
    file exists relative to the working directory.

    Raises:
        CourseError: if neither exists (the message lists the shipped courses).
    """
    path = Path(name_or_path)
    if path.is_file():
        return path
    shipped = config_dir() / COURSES_SUBDIR / path.with_suffix(".yaml").name
    if len(path.parts) == 1 and shipped.is_file():
        return shipped
    names = ", ".join(course.stem for course in shipped_course_paths()) or "none"
    raise CourseError(f"{name_or_path}: no such course file (nor {shipped}); shipped courses: "
                      f"{names}")


def shipped_course_paths() -> tuple[Path, ...]:
    """Return the course files shipped in ``config/courses/``, sorted by name."""
    return tuple(sorted((config_dir() / COURSES_SUBDIR).glob("*.yaml")))
