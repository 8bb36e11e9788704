"""Conformance with the official SDK: the 60 exchanges of ``data/a1_lowlevel_vectors.jsonl``."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from a1_robot.lowlevel import (
    CrcError,
    LowCmd,
    decode_lowcmd,
    decode_lowstate,
    encode_lowcmd,
    encode_lowstate,
)

VECTORS_PATH = Path(__file__).parent / "data" / "a1_lowlevel_vectors.jsonl"
VECTORS = [json.loads(line) for line in VECTORS_PATH.read_text().splitlines() if line.strip()]
VALID = [v for v in VECTORS if v["lowstate_crc_valid"]]
INVALID = [v for v in VECTORS if not v["lowstate_crc_valid"]]


def lowcmd_from_vector(fields: dict) -> LowCmd:
    motors = fields["motorCmd"]
    return LowCmd(
        mode=np.array([m["mode"] for m in motors], dtype=np.uint8),
        q=np.array([m["q"] for m in motors], dtype=np.float64),
        dq=np.array([m["dq"] for m in motors], dtype=np.float64),
        tau=np.array([m["tau"] for m in motors], dtype=np.float64),
        kp=np.array([m["Kp"] for m in motors], dtype=np.float64),
        kd=np.array([m["Kd"] for m in motors], dtype=np.float64),
        level_flag=fields["levelFlag"],
        comm_version=fields["commVersion"],
        robot_id=fields["robotID"],
        sn=fields["SN"],
        bandwidth=fields["bandWidth"],
        led=np.array(fields["led"], dtype=np.uint8),
        wireless_remote=np.array(fields["wirelessRemote"], dtype=np.uint8),
    )


def f32(values: object) -> np.ndarray:
    """The vectors print float32 values with 9 significant digits: float32 of them is exact."""
    return np.asarray(values, dtype=np.float64).astype(np.float32)


def test_the_vector_file_is_the_full_set():
    assert len(VECTORS) == 60
    assert len(INVALID) >= 1
    assert all(v["lowstate"] is None for v in INVALID)


@pytest.mark.parametrize("vector", VECTORS, ids=lambda v: f"k{v['k']}")
def test_encode_lowcmd_reproduces_the_sdk_bytes(vector):
    assert encode_lowcmd(lowcmd_from_vector(vector["lowcmd"])).hex() == vector["lowcmd_hex"]


@pytest.mark.parametrize("vector", VECTORS, ids=lambda v: f"k{v['k']}")
def test_decode_lowcmd_recovers_the_commanded_fields(vector):
    fields = vector["lowcmd"]
    cmd = decode_lowcmd(bytes.fromhex(vector["lowcmd_hex"]))
    motors = fields["motorCmd"]
    np.testing.assert_array_equal(cmd.mode, [m["mode"] for m in motors])
    np.testing.assert_array_equal(f32(cmd.q), f32([m["q"] for m in motors]))
    np.testing.assert_array_equal(f32(cmd.dq), f32([m["dq"] for m in motors]))
    # The i16 fields lose everything below one count; truncation never adds magnitude.
    for name, key, scale in (("tau", "tau", 256), ("kp", "Kp", 32), ("kd", "Kd", 16)):
        sent = np.array([m[key] for m in motors])
        got = getattr(cmd, name)
        assert np.all(np.abs(got) <= np.abs(sent) + 1e-12), name
        assert np.all(np.abs(sent - got) < 1.0 / scale), name
    assert encode_lowcmd(cmd).hex() == vector["lowcmd_hex"]


@pytest.mark.parametrize("vector", VALID, ids=lambda v: f"k{v['k']}")
def test_decode_lowstate_matches_the_sdk_fields(vector):
    want = vector["lowstate"]
    state = decode_lowstate(bytes.fromhex(vector["lowstate_hex"]))
    assert (state.level_flag, state.comm_version, state.robot_id, state.sn, state.bandwidth) == (
        want["levelFlag"], want["commVersion"], want["robotID"], want["SN"], want["bandWidth"]
    )
    imu = want["imu"]
    for name in ("quaternion", "gyroscope", "accelerometer", "rpy"):
        np.testing.assert_array_equal(f32(getattr(state, f"imu_{name}")), f32(imu[name]), name)
    assert state.imu_temperature == imu["temperature"]
    motors = want["motorState"]
    for name, key in (("q", "q"), ("dq", "dq"), ("tau_est", "tauEst"), ("q_raw", "q_raw"),
                      ("dq_raw", "dq_raw")):
        np.testing.assert_array_equal(
            f32(getattr(state, name)), f32([m[key] for m in motors]), name
        )
    for name, key in (("mode", "mode"), ("ddq", "ddq"), ("ddq_raw", "ddq_raw"),
                      ("motor_temperature", "temperature")):
        np.testing.assert_array_equal(getattr(state, name), [m[key] for m in motors], name)
    np.testing.assert_array_equal(state.foot_force, want["footForce"])
    assert want["footForceEst"] == [0, 0, 0, 0]  # the SDK never decodes it; neither do we
    assert not hasattr(state, "foot_force_est")
    assert state.tick == want["tick"]
    np.testing.assert_array_equal(state.wireless_remote, want["wirelessRemote"])


@pytest.mark.parametrize("vector", VALID, ids=lambda v: f"k{v['k']}")
def test_encode_lowstate_round_trips_every_decoded_field(vector):
    frame = bytes.fromhex(vector["lowstate_hex"])
    state = decode_lowstate(frame)
    again = encode_lowstate(state)
    # Everything but the reserve words and footForceEst (not decoded) must be identical.
    unreserved = [(0, 63)] + [(63 + 32 * i, 63 + 32 * i + 24) for i in range(20)]
    unreserved += [(703, 711), (719, 763)]
    for start, stop in unreserved:
        assert again[start:stop] == frame[start:stop], (start, stop)
    again_state = decode_lowstate(again)
    for name in state.__dataclass_fields__:
        np.testing.assert_array_equal(getattr(again_state, name), getattr(state, name), name)


@pytest.mark.parametrize("vector", INVALID, ids=lambda v: f"k{v['k']}")
def test_decode_lowstate_rejects_every_frame_the_sdk_rejected(vector):
    with pytest.raises(CrcError):
        decode_lowstate(bytes.fromhex(vector["lowstate_hex"]))
