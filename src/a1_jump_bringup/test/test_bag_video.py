"""``a1-jump plot --video``'s frames, without a GL: a bag's poses to MuJoCo's qpos and camera.

A synthetic bag (ground truth at 200 Hz, LowStates at 1 kHz, two stones) is turned into frames
by the real code with a fake renderer that keeps what each frame was given: each frame poses
the robot at the latest samples at or before its time, the camera follows the trunk's x, and
the encoder writes every frame. The probe names a GL backend that does not work.
"""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import mujoco
import numpy as np
import pytest

from a1_jump_bringup import bag_video
from a1_jump_bringup.bag_data import BagData
from a1_robot import interfaces
from a1_robot.joint_order import SDK_JOINT_NAMES
from a1_sim_bridge.mujoco_model import ROOT_JOINT

ODOM_HZ, LOOP_HZ, DURATION_S = 200.0, 1000.0, 0.5


def _odometry(time_s: float, x: float) -> SimpleNamespace:
    ns = round(time_s * 1e9)
    point = SimpleNamespace(x=x, y=0.01, z=0.3 + 0.1 * time_s)
    turn = 0.5 * 0.2 * time_s  # a pitch that grows: half angle
    orientation = SimpleNamespace(w=np.cos(turn), x=0.0, y=np.sin(turn), z=0.0)
    return SimpleNamespace(header=SimpleNamespace(stamp=SimpleNamespace(
        sec=ns // 10**9, nanosec=ns % 10**9)), pose=SimpleNamespace(pose=SimpleNamespace(
            position=point, orientation=orientation)))


def _marker(x: float) -> SimpleNamespace:
    return SimpleNamespace(pose=SimpleNamespace(position=SimpleNamespace(x=x, y=0.0, z=-0.5)),
                           scale=SimpleNamespace(x=0.5, y=0.5, z=1.0))


def synthetic_bag(pose_topic: interfaces.Topic = interfaces.GROUND_TRUTH_ODOM) -> BagData:
    odom_t = np.arange(0.0, DURATION_S, 1.0 / ODOM_HZ)
    loop_t = np.arange(0.0, DURATION_S, 1.0 / LOOP_HZ)
    layout = interfaces.LOW_STATE_LAYOUT
    states = np.zeros((len(loop_t), layout.size))
    states[:, layout.index("stamp_s")] = loop_t
    for motor in range(12):
        states[:, 2 + motor] = 0.1 * motor + loop_t  # q of each motor: its own ramp
    data = BagData(Path("synthetic"), {})
    data.arrays[interfaces.LOOP_LOW_STATE.name] = (loop_t, states)
    data.messages[pose_topic.name] = [(t, _odometry(t, 2.0 * t)) for t in odom_t]
    data.messages[interfaces.TERRAIN_STONES.name] = [
        (0.0, SimpleNamespace(markers=[_marker(0.0), _marker(0.7)]))]
    return data


class FakeRenderer:
    """Keeps each frame's qpos and camera target; the image says the frame's index."""

    def __init__(self) -> None:
        self.qpos: list[np.ndarray] = []
        self.lookat: list[np.ndarray] = []
        self.model = None

    def update_scene(self, data, camera) -> None:
        self.qpos.append(data.qpos.copy())
        self.lookat.append(np.array(camera.lookat))

    def render(self) -> np.ndarray:
        return np.full((48, 64, 3), len(self.qpos) % 256, dtype=np.uint8)


def test_the_track_takes_the_latest_samples_at_or_before_each_frame():
    data = synthetic_bag()
    track = bag_video.video_track(data, fps=20.0)
    odom_t = np.arange(0.0, DURATION_S, 1.0 / ODOM_HZ)
    assert track.pose_topic == interfaces.GROUND_TRUTH_ODOM.name
    np.testing.assert_allclose(np.diff(track.times_s), 0.05)
    assert track.times_s[0] == 0.0 and track.times_s[-1] <= odom_t[-1]
    for index, t in enumerate(track.times_s):
        latest = odom_t[odom_t <= t + 1e-12][-1]
        assert track.base_position_m[index, 0] == pytest.approx(2.0 * latest)
        loop_latest = np.floor(t * LOOP_HZ + 1e-9) / LOOP_HZ
        np.testing.assert_allclose(track.joint_angles_rad[index],
                                   0.1 * np.arange(12) + loop_latest, atol=1e-12)


def test_without_ground_truth_the_loops_odometry_poses_the_trunk():
    track = bag_video.video_track(synthetic_bag(interfaces.A1_ODOM), fps=10.0)
    assert track.pose_topic == interfaces.A1_ODOM.name
    data = synthetic_bag()
    del data.messages[interfaces.GROUND_TRUTH_ODOM.name]
    with pytest.raises(bag_video.VideoError, match="no trunk pose"):
        bag_video.video_track(data)


def test_each_frame_poses_the_robot_from_the_track_and_follows_its_x():
    data = synthetic_bag()
    track = bag_video.video_track(data, fps=20.0)
    model = bag_video.render_model(bag_video.stone_boxes(data), (64, 48))
    stones = [g for g in range(model.ngeom) if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX
              and model.geom_bodyid[g] == 0]
    assert len(stones) == 2
    renderer = FakeRenderer()
    frames = list(bag_video.render_frames(model, track, renderer))
    assert len(frames) == len(track.times_s) == len(renderer.qpos)
    assert [int(f[0, 0, 0]) for f in frames] == list(range(1, len(frames) + 1))
    root = model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, ROOT_JOINT)]
    joints = [model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)]
              for name in SDK_JOINT_NAMES]
    for index, qpos in enumerate(renderer.qpos):
        np.testing.assert_array_equal(qpos[root:root + 3], track.base_position_m[index])
        np.testing.assert_array_equal(qpos[root + 3:root + 7], track.base_quaternion_wxyz[index])
        np.testing.assert_array_equal(qpos[joints], track.joint_angles_rad[index])
        assert renderer.lookat[index][0] == track.base_position_m[index, 0]
    assert len({tuple(look) for look in renderer.lookat}) == len(frames)  # the camera moves


def test_the_encoder_writes_every_frame(tmp_path):
    import imageio_ffmpeg

    frames = [np.full((48, 64, 3), 10 * i, dtype=np.uint8) for i in range(12)]
    assert bag_video.write_mp4(iter(frames), tmp_path / "run.mp4", 30.0) == 12
    reader = imageio_ffmpeg.read_frames(str(tmp_path / "run.mp4"))
    meta = next(reader)
    assert tuple(meta["size"]) == (64, 48)
    assert sum(1 for _ in reader) == 12
    with pytest.raises(bag_video.VideoError, match="no frame"):
        bag_video.write_mp4(iter([]), tmp_path / "empty.mp4", 30.0)


def test_a_gl_backend_that_does_not_render_is_named_with_its_error(monkeypatch):
    monkeypatch.setenv("MUJOCO_GL", "not-a-gl")
    backend, problems = bag_video.offscreen_gl()
    assert backend is None
    assert list(problems) == ["not-a-gl"] and problems["not-a-gl"], problems


def test_without_an_offscreen_gl_render_video_says_so(monkeypatch, tmp_path):
    monkeypatch.setattr(bag_video, "offscreen_gl",
                        lambda: (None, {"egl": "EGL: cannot open display", "osmesa": "no lib"}))
    with pytest.raises(bag_video.NoOffscreenGlError,
                       match=r"no offscreen OpenGL here \(MUJOCO_GL=egl: EGL"):
        bag_video.render_video(tmp_path / "bag", tmp_path / "run.mp4")
    assert not (tmp_path / "run.mp4").exists()
