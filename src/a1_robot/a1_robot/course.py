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

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from a1_robot.config_paths import config_dir
from a1_robot.urdf import foot_collision_radius_m
from a1_robot.yaml_checks import YamlChecks, load_yaml_file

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

_KNOWN_KEYS = (
    "name",
    "description",
    "distances_m",
    "heights_m",
    "payload_kg",
    "front_box_height_m",
    "margin_m",
    "stone_width_m",
    "flat_ground",
)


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

    name: str
    distances_m: tuple[float, ...]
    heights_m: tuple[float, ...]
    payload_kg: float = 0.0
    front_box_height_m: float = 0.0
    margin_m: float = DEFAULT_MARGIN_M
    stone_width_m: float = DEFAULT_STONE_WIDTH_M
    flat_ground: bool = False
    path: Path | None = field(default=None, compare=False)
    description: str = field(default="", compare=False)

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
            non-positive distance, value out of range (see the module's ``*_RANGE``/``MAX_*``).
    """
    checks = YamlChecks(source, CourseError)
    fail = checks.fail
    number = checks.number

    def number_in(key: str, default: float, low: float, high: float) -> float:
        value = number(raw.get(key, default), key)
        if not low <= value <= high:
            raise fail(key, f"out of range: {value} not in [{low}, {high}]")
        return value

    if not isinstance(raw, dict):
        raise CourseError(f"{source}: a course must be a YAML mapping, got {type(raw).__name__}")
    for key in raw:
        if key not in _KNOWN_KEYS:
            raise fail(str(key), f"unknown key (known: {', '.join(_KNOWN_KEYS)})")
    if "distances_m" not in raw:
        raise fail("distances_m", "missing (one centre-to-centre distance per jump)")

    distances = checks.number_list(raw["distances_m"], "distances_m")
    if not distances:
        raise fail("distances_m", "wrong length: empty, need at least one jump")
    for i, d in enumerate(distances):
        if d <= 0.0:
            raise fail(f"distances_m[{i}]", f"non-positive distance: {d}")
        if d > MAX_DISTANCE_M:
            raise fail(f"distances_m[{i}]", f"out of range: {d} m > {MAX_DISTANCE_M} m")

    if "heights_m" in raw:
        heights = checks.number_list(raw["heights_m"], "heights_m")
        if len(heights) != len(distances):
            raise fail(
                "heights_m",
                f"wrong length: {len(heights)} heights for {len(distances)} jumps "
                f"(one per entry of distances_m)",
            )
    else:
        heights = [0.0] * len(distances)
    for i, h in enumerate(heights):
        if abs(h) > MAX_ABS_HEIGHT_M:
            raise fail(f"heights_m[{i}]", f"out of range: |{h}| m > {MAX_ABS_HEIGHT_M} m")

    payload = number_in("payload_kg", 0.0, *PAYLOAD_RANGE_KG)
    box = number_in("front_box_height_m", 0.0, *FRONT_BOX_HEIGHT_RANGE_M)
    margin = number(raw.get("margin_m", DEFAULT_MARGIN_M), "margin_m")
    if margin < 0.0:
        raise fail("margin_m", f"negative margin: {margin}")
    if margin > MAX_MARGIN_M:
        raise fail("margin_m", f"out of range: {margin} m > {MAX_MARGIN_M} m")
    width = number(raw.get("stone_width_m", DEFAULT_STONE_WIDTH_M), "stone_width_m")
    if not 0.0 < width <= MAX_STONE_WIDTH_M:
        raise fail("stone_width_m", f"out of range: {width} not in (0, {MAX_STONE_WIDTH_M}]")

    flat_ground = raw.get("flat_ground", False)
    if not isinstance(flat_ground, bool):
        raise fail("flat_ground", f"must be true or false, got {flat_ground!r}")
    if flat_ground and any(h != 0.0 for h in heights):
        raise fail("heights_m", "must all be 0 with flat_ground: true")

    name = raw.get("name", default_name)
    if not isinstance(name, str) or not name:
        raise fail("name", f"must be a non-empty string, got {name!r}")
    description = raw.get("description", "")
    if not isinstance(description, str):
        raise fail("description", f"must be a string, got {description!r}")

    return Course(
        name=name,
        distances_m=tuple(distances),
        heights_m=tuple(heights),
        payload_kg=payload,
        front_box_height_m=box,
        margin_m=margin,
        stone_width_m=width,
        flat_ground=flat_ground,
        path=Path(source) if source and not source.startswith("<") else None,
        description=description,
    )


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
