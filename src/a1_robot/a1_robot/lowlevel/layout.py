"""Wire layout of the A1 low-level frames (SDK v3.2 - v3.3.4) as numpy structured dtypes.

The SDK's header structs (``comm.h``) are not what goes on the wire: the library packs them into
shorter frames, LowCmd = 610 bytes and LowState = 771 bytes, little-endian and packed, each ending
in a CRC word. The dtypes below describe those frames byte for byte (offsets are explicit, so
numpy adds no padding) and are checked against the official library's conformance vectors in
``a1_robot/test/test_lowlevel_vectors.py``. Field names are snake_case versions of the SDK's.
"""

from __future__ import annotations

import numpy as np

LEVEL_FLAG_LOWLEVEL = 0xFF
"""``levelFlag`` of every low-level frame (A1; Go1 differs)."""

NUM_MOTOR_SLOTS = 20
"""Motor blocks per frame; the A1 uses slots 0..11 (SDK order), 12..19 are unused."""

NUM_LEGS = 4

LOWCMD_LENGTH = 610
"""Bytes of a LowCmd frame on the wire."""

LOWSTATE_LENGTH = 771
"""Bytes of a LowState frame on the wire."""

LOWCMD_CRC_WORDS = LOWCMD_LENGTH // 4 - 1
"""CRC coverage of a LowCmd: 151 little-endian u32 words, bytes 0..603."""

LOWSTATE_CRC_WORDS = LOWSTATE_LENGTH // 4 - 1
"""CRC coverage of a LowState: 191 little-endian u32 words, bytes 0..763."""

LOWCMD_CRC_OFFSET = 606
LOWSTATE_CRC_OFFSET = 767

TAU_SCALE = 256.0
"""LowCmd ``tau`` and LowState ``tauEst`` travel as i16 of ``value * 256`` [N m]."""
KP_SCALE = 32.0
"""LowCmd ``Kp`` travels as i16 of ``Kp * 32`` [N m / rad]."""
KD_SCALE = 16.0
"""LowCmd ``Kd`` travels as i16 of ``Kd * 16`` [N m s / rad]."""
KP_MAX = 32767.0 / KP_SCALE
"""The largest ``Kp`` the wire holds (~1024 N m / rad); a larger one is clamped to it."""
KD_MAX = 32767.0 / KD_SCALE
"""The largest ``Kd`` the wire holds (~2048 N m s / rad); a larger one is clamped to it."""

_HEADER_NAMES = ["level_flag", "comm_version", "robot_id", "sn", "bandwidth"]
_HEADER_FORMATS = ["u1", "<u2", "<u2", "<u4", "u1"]
_HEADER_OFFSETS = [0, 1, 3, 5, 9]
HEADER_LENGTH = 10

MOTOR_CMD_DTYPE = np.dtype(
    {
        "names": ["mode", "q", "dq", "tau", "kp", "kd", "reserve"],
        "formats": ["u1", "<f4", "<f4", "<i2", "<i2", "<i2", ("<u4", (3,))],
        "offsets": [0, 1, 5, 9, 11, 13, 15],
        "itemsize": 27,
    }
)
"""One 27-byte motor command block; ``tau``, ``kp``, ``kd`` hold the scaled i16 values."""

LOWCMD_DTYPE = np.dtype(
    {
        "names": [*_HEADER_NAMES, "motor", "led", "wireless_remote", "reserve", "crc"],
        "formats": [
            *_HEADER_FORMATS,
            (MOTOR_CMD_DTYPE, (NUM_MOTOR_SLOTS,)),
            ("u1", (NUM_LEGS, 3)),
            ("u1", (40,)),
            "<u4",
            "<u4",
        ],
        "offsets": [*_HEADER_OFFSETS, HEADER_LENGTH, 550, 562, 602, LOWCMD_CRC_OFFSET],
        "itemsize": LOWCMD_LENGTH,
    }
)
"""The 610-byte LowCmd frame (PC -> robot). Bytes 604-605 are neither a field nor CRC-covered."""

IMU_DTYPE = np.dtype(
    {
        "names": ["quaternion", "gyroscope", "accelerometer", "rpy", "temperature"],
        "formats": [("<f4", (4,)), ("<f4", (3,)), ("<f4", (3,)), ("<f4", (3,)), "i1"],
        "offsets": [0, 16, 28, 40, 52],
        "itemsize": 53,
    }
)
"""The 53-byte IMU block: quaternion (w, x, y, z), gyroscope [rad/s], accelerometer [m/s^2],
rpy [rad], temperature [deg C]."""

MOTOR_STATE_DTYPE = np.dtype(
    {
        "names": [
            "mode", "q", "dq", "ddq", "tau_est", "q_raw", "dq_raw", "ddq_raw", "temperature",
            "reserve",
        ],
        "formats": [
            "u1", "<f4", "<f4", "<i2", "<i2", "<f4", "<f4", "<i2", "i1", ("<u4", (2,)),
        ],
        "offsets": [0, 1, 5, 9, 11, 13, 17, 21, 23, 24],
        "itemsize": 32,
    }
)
"""One 32-byte motor state block; ``tau_est`` holds the scaled i16 value, ``ddq`` is unscaled."""

LOWSTATE_DTYPE = np.dtype(
    {
        "names": [
            *_HEADER_NAMES, "imu", "motor", "foot_force", "foot_force_est", "tick",
            "wireless_remote", "reserve", "crc",
        ],
        "formats": [
            *_HEADER_FORMATS,
            IMU_DTYPE,
            (MOTOR_STATE_DTYPE, (NUM_MOTOR_SLOTS,)),
            ("<i2", (NUM_LEGS,)),
            ("<i2", (NUM_LEGS,)),
            "<u4",
            ("u1", (40,)),
            "<u4",
            "<u4",
        ],
        "offsets": [*_HEADER_OFFSETS, HEADER_LENGTH, 63, 703, 711, 719, 723, 763,
                    LOWSTATE_CRC_OFFSET],
        "itemsize": LOWSTATE_LENGTH,
    }
)
"""The 771-byte LowState frame (robot -> PC)."""


def field_byte_indices(frame_dtype: np.dtype, path: tuple[str, ...]) -> np.ndarray:
    """Return the frame byte offsets of every element of the field at ``path``, in element order.

    Subarrays are walked in C order and each element's bytes stay together, so
    ``frame_bytes[field_byte_indices(LOWCMD_DTYPE, ("motor", "q"))].view("<f4")`` are the 20
    commanded positions. The codec gathers and scatters whole groups of fields with one
    fancy-index this way.

    Raises:
        KeyError: if ``path`` names no field of ``frame_dtype``.
    """
    starts = np.zeros(1, dtype=np.intp)
    dtype = frame_dtype
    for name in path:
        if dtype.fields is None or name not in dtype.fields:
            raise KeyError(f"no field {name!r} along {path} in {frame_dtype}")
        dtype, offset = dtype.fields[name][:2]
        starts = starts + offset
        if dtype.subdtype is not None:
            base, shape = dtype.subdtype
            count = int(np.prod(shape))
            starts = (starts[:, None] + np.arange(count) * base.itemsize).ravel()
            dtype = base
    return (starts[:, None] + np.arange(dtype.itemsize)).ravel()
