"""``a1-jump plot BAG --video``: an MP4 of a recorded run, drawn by MuJoCo from the bag alone.

What is drawn: the A1 of the URDF (its collision geometry, as the simulator has it: the meshes
are not shipped) on the stones of ``/terrain/stones`` (boxes) over a floor, posed at every
frame from the bag: the trunk from the ground truth ``/a1/ground_truth/odom`` (a bag without
it, e.g. from the robot: the loop's own ``/a1/odom``), the 12 joints from the measured angles
of ``/a1/loop/low_state``. Frames are every ``1 / fps`` of robot time, each from the latest
sample at or before it; the camera looks from the side (from -y), following the trunk's x, so
the video plays at the robot's speed.

Offscreen OpenGL: MuJoCo's ``Renderer`` needs ``MUJOCO_GL`` ``egl`` or ``osmesa`` where there
is no screen, and picks its GL once, when ``mujoco`` is imported. :func:`offscreen_gl` therefore
tries each (or only the one ``MUJOCO_GL`` names) in a subprocess, and :func:`render_video` sets
the one that worked before importing MuJoCo; without one it raises :class:`NoOffscreenGlError`
with each backend's error. The encoder is the ffmpeg binary that ``imageio-ffmpeg``'s wheel
ships (H.264, yuv420p: what browsers and players take).
"""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from a1_jump_bringup.bag_data import BagData, odometry_poses, read_bag
from a1_robot import interfaces
from a1_robot.joint_order import NUM_MOTORS, SDK_JOINT_NAMES

GL_BACKENDS = ("egl", "osmesa")
"""MuJoCo's offscreen GL backends on Linux, in the order tried."""
PROBE_TIMEOUT_S = 60.0
DEFAULT_FPS = 30.0
DEFAULT_SIZE_PX = (640, 480)
"""Width and height (multiples of 16: what H.264 encoders take without rescaling)."""
CAMERA_DISTANCE_M = 1.6
CAMERA_ELEVATION_DEG = -12.0
CAMERA_AZIMUTH_DEG = 90.0
"""Looking along +y: the run goes left to right."""
ROBOT_RGBA = (0.85, 0.45, 0.15, 1.0)
FLOOR_RGBA = (0.2, 0.25, 0.3, 1.0)
_PROBE = ("import mujoco\n"
          "model = mujoco.MjModel.from_xml_string('<mujoco/>')\n"
          "renderer = mujoco.Renderer(model, 16, 16)\n"
          "renderer.render()\n"
          "renderer.close()\n"
          "print('offscreen GL ok')\n")


class VideoError(RuntimeError):
    """The video cannot be made from this bag (the message says why)."""


class NoOffscreenGlError(VideoError):
    """No offscreen OpenGL here: nothing can be rendered (the message lists each backend)."""


class FrameRenderer(Protocol):
    """What a frame needs of ``mujoco.Renderer``."""

    def update_scene(self, data: Any, camera: Any) -> None:
        """Take the scene of ``data`` seen by ``camera``."""

    def render(self) -> np.ndarray:
        """Return the scene as an (height, width, 3) uint8 image."""


@dataclass(frozen=True)
class VideoTrack:
    """The robot's pose at each frame (robot time).

    Attributes:
        times_s: (n,) frame times.
        base_position_m: (n, 3) trunk position in ``world``.
        base_quaternion_wxyz: (n, 4) trunk orientation in ``world``.
        joint_angles_rad: (n, 12) measured joint angles, SDK order.
        pose_topic: where the trunk's pose came from.
    """

    times_s: np.ndarray
    base_position_m: np.ndarray
    base_quaternion_wxyz: np.ndarray
    joint_angles_rad: np.ndarray
    pose_topic: str


def _latest(times: np.ndarray, at: np.ndarray) -> np.ndarray:
    """Index of the latest sample at or before each of ``at`` (the first one before it)."""
    return np.clip(np.searchsorted(times, at, side="right") - 1, 0, len(times) - 1)


def video_track(data: BagData, fps: float = DEFAULT_FPS) -> VideoTrack:
    """Return the frames' poses of the bag (module docstring).

    Raises:
        VideoError: no trunk pose, no LowState, or no time the two share.
    """
    if not fps > 0.0:
        raise VideoError(f"fps must be positive, got {fps}")
    for topic in (interfaces.GROUND_TRUTH_ODOM, interfaces.A1_ODOM):
        poses = odometry_poses(data, topic)
        if poses is not None:
            break
    else:
        raise VideoError(f"{data.path}: no trunk pose (neither {interfaces.GROUND_TRUTH_ODOM.name}"
                         f" nor {interfaces.A1_ODOM.name})")
    pose_times, positions, quaternions = poses
    joint_times, low_states = data.array(interfaces.LOOP_LOW_STATE)
    if len(joint_times) == 0:
        raise VideoError(f"{data.path}: no {interfaces.LOOP_LOW_STATE.name} (joint angles)")
    layout = interfaces.LOW_STATE_LAYOUT
    angle_columns = [layout.index(c) for c in layout.channels
                     if c.startswith("q_") and c.endswith("_rad")]
    if len(angle_columns) != NUM_MOTORS:
        raise VideoError(f"LOW_STATE_LAYOUT has {len(angle_columns)} joint angles, not 12")
    joint_times = low_states[:, layout.index("stamp_s")]
    start = max(pose_times[0], joint_times[0])
    end = min(pose_times[-1], joint_times[-1])
    if not end > start:
        raise VideoError(f"{data.path}: the trunk pose and the joint angles share no time")
    times = np.arange(start, end + 1e-9, 1.0 / fps)
    pose_at, joints_at = _latest(pose_times, times), _latest(joint_times, times)
    return VideoTrack(times, positions[pose_at], quaternions[pose_at],
                      low_states[joints_at][:, angle_columns], topic.name)


def stone_boxes(data: BagData) -> list[tuple[np.ndarray, np.ndarray]]:
    """Each stone's box ``(centre (3,) m, full size (3,) m)`` from the last ``/terrain/stones``."""
    items = data.messages.get(interfaces.TERRAIN_STONES.name, [])
    if not items:
        return []
    return [(np.array([m.pose.position.x, m.pose.position.y, m.pose.position.z]),
             np.array([m.scale.x, m.scale.y, m.scale.z])) for m in items[-1][1].markers]


def render_model(stones: list[tuple[np.ndarray, np.ndarray]],
                 size_px: tuple[int, int] = DEFAULT_SIZE_PX) -> Any:
    """Return the MuJoCo model drawn: the URDF's A1 on a free joint, the stones, a floor."""
    import mujoco

    from a1_robot.urdf import a1_urdf_path
    from a1_sim_bridge.mujoco_model import ROOT_JOINT, STONE_RGBA, TRUNK_BODY

    spec = mujoco.MjSpec.from_file(str(a1_urdf_path()))
    spec.compiler.discardvisual = True
    spec.body(TRUNK_BODY).add_freejoint(name=ROOT_JOINT)
    for geom in spec.geoms:
        geom.rgba = ROBOT_RGBA
    world = spec.worldbody
    # (no contype / conaffinity 0: discardvisual drops such geoms; nothing is simulated here)
    for center, size in stones:
        world.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, pos=center, size=0.5 * size,
                       rgba=STONE_RGBA)
    floor_z = min((c[2] - 0.5 * s[2] for c, s in stones), default=0.0)
    world.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, pos=[0.0, 0.0, floor_z],
                   size=[0.0, 0.0, 0.05], rgba=FLOOR_RGBA)
    world.add_light(pos=[0.0, -1.0, 3.0], dir=[0.0, 0.3, -1.0],
                    type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL)
    spec.visual.headlight.ambient = [0.35] * 3
    spec.visual.headlight.diffuse = [0.5] * 3
    spec.visual.global_.offwidth, spec.visual.global_.offheight = size_px
    return spec.compile()


def render_frames(model: Any, track: VideoTrack, renderer: FrameRenderer) -> Iterator[np.ndarray]:
    """Yield one image per frame of ``track``: the robot posed, the camera following its x."""
    import mujoco

    from a1_sim_bridge.mujoco_model import ROOT_JOINT

    def qpos_address(name: str) -> int:
        return int(model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)])

    root = qpos_address(ROOT_JOINT)
    joints = [qpos_address(name) for name in SDK_JOINT_NAMES]
    data = mujoco.MjData(model)
    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_FREE
    camera.distance = CAMERA_DISTANCE_M
    camera.azimuth = CAMERA_AZIMUTH_DEG
    camera.elevation = CAMERA_ELEVATION_DEG
    camera_z = float(np.median(track.base_position_m[:, 2]))
    for index in range(len(track.times_s)):
        data.qpos[root:root + 3] = track.base_position_m[index]
        data.qpos[root + 3:root + 7] = track.base_quaternion_wxyz[index]
        data.qpos[joints] = track.joint_angles_rad[index]
        mujoco.mj_kinematics(model, data)
        camera.lookat[:] = (track.base_position_m[index, 0], 0.0, camera_z)
        renderer.update_scene(data, camera)
        yield renderer.render()


def write_mp4(frames: Iterable[np.ndarray], path: Path, fps: float) -> int:
    """Encode ``frames`` (each (h, w, 3) uint8, all one size) as H.264; returns how many.

    Raises:
        VideoError: no frame.
    """
    import imageio_ffmpeg

    writer = None
    count = 0
    try:
        for frame in frames:
            image = np.ascontiguousarray(frame, dtype=np.uint8)
            if writer is None:
                height, width = image.shape[:2]
                writer = imageio_ffmpeg.write_frames(
                    str(path), (width, height), fps=fps, codec="libx264",
                    pix_fmt_in="rgb24", pix_fmt_out="yuv420p", quality=None,
                    output_params=["-crf", "23"])
                writer.send(None)
            writer.send(image)
            count += 1
    finally:
        if writer is not None:
            writer.close()
    if count == 0:
        raise VideoError(f"{path}: no frame to write")
    return count


def offscreen_gl() -> tuple[str | None, dict[str, str]]:
    """Return the first offscreen GL backend that renders here, and each failed one's error.

    Only ``MUJOCO_GL``'s backend when it is set, otherwise :data:`GL_BACKENDS` in turn, each in
    a fresh interpreter (MuJoCo binds its GL at import).
    """
    requested = os.environ.get("MUJOCO_GL", "").strip().lower()
    problems: dict[str, str] = {}
    for backend in (requested,) if requested else GL_BACKENDS:
        try:
            probe = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True,
                                   text=True, timeout=PROBE_TIMEOUT_S,
                                   env=dict(os.environ, MUJOCO_GL=backend))
        except subprocess.TimeoutExpired:
            problems[backend] = f"no answer in {PROBE_TIMEOUT_S:.0f} s"
            continue
        if probe.returncode == 0 and "offscreen GL ok" in probe.stdout:
            return backend, problems
        lines = [line for line in probe.stderr.strip().splitlines() if line.strip()]
        problems[backend] = lines[-1] if lines else f"exit status {probe.returncode}"
    return None, problems


def render_video(bag: Path, path: Path, fps: float = DEFAULT_FPS,
                 size_px: tuple[int, int] = DEFAULT_SIZE_PX) -> int:
    """Render the bag's run into the MP4 ``path``; returns the frames written.

    Raises:
        NoOffscreenGlError: no backend renders here.
        VideoError: the bag lacks what a frame needs, or MuJoCo was imported in this process
            with another GL before.
        BagReadError: not a readable bag.
    """
    backend, problems = offscreen_gl()
    if backend is None:
        tried = "; ".join(f"MUJOCO_GL={name}: {error}" for name, error in problems.items())
        raise NoOffscreenGlError(f"no offscreen OpenGL here ({tried}); install EGL (libegl1 and "
                            "Mesa's libegl-mesa0) or OSMesa, or set MUJOCO_GL to one that works")
    if "mujoco" in sys.modules and os.environ.get("MUJOCO_GL", "").lower() != backend:
        raise VideoError(f"MuJoCo was imported before MUJOCO_GL={backend} could be set: render "
                         "the video in a process of its own (a1-jump plot BAG --video)")
    os.environ["MUJOCO_GL"] = backend
    import mujoco

    data = read_bag(bag)
    track = video_track(data, fps)
    model = render_model(stone_boxes(data), size_px)
    renderer = mujoco.Renderer(model, size_px[1], size_px[0])
    try:
        return write_mp4(render_frames(model, track, renderer), path, fps)
    finally:
        renderer.close()
