"""Encode and decode LowCmd / LowState frames exactly as the A1 SDK (v3.2 - v3.3.4) does.

Both directions of both frames are here, so the PD node (encode LowCmd, decode LowState) and the
simulator (decode LowCmd, encode LowState) share one implementation.

Rules the SDK follows and this codec reproduces:

- Floats travel as float32; ``tau``, ``Kp``, ``Kd`` and ``tauEst`` as i16 of
  ``float32(value) * scale`` truncated toward zero (scales 256, 32, 16, 256).
- The CRC (:mod:`a1_robot.lowlevel.crc`) covers all whole words before the CRC word.

Where the SDK is unsafe, this codec is stricter:

- A scaled value outside the i16 range is clamped to it, never wrapped (the SDK keeps the low 16
  bits, so ``tau = 130`` would become about -126 N m).
- A value its field cannot carry raises instead of being sent, naming the field:
  :class:`CommandValueError` for a LowCmd, :class:`StateValueError` for a LowState. That is a
  non-finite or float32-overflowing float (``q``, ``dq``, ``tau``, ``Kp``, ``Kd``; every float
  and scaled field of a LowState, ``tauEst`` included: a NaN would otherwise become an arbitrary
  i16), a non-integer or out-of-range byte field (``mode``, ``led``, ``wireless_remote``,
  temperatures) or header field (``levelFlag`` u8, ``commVersion`` u16, ``robotID`` u16, ``SN``
  u32, ``bandWidth`` u8). Only ``tick`` wraps, modulo 2**32, as the robot's counter does.
- Decoding checks length, levelFlag and CRC, in that order, and raises a :class:`FrameError`
  subclass; a rejected frame never yields a command or a state. A frame that passes carries
  whatever float32 bit patterns its sender put in it (NaN, signalling NaN, inf): they are
  decoded as they are, without floating-point warnings; judging them is the receiver's job.
"""

from __future__ import annotations

import enum
import struct
from typing import NoReturn

import numpy as np

from a1_robot.lowlevel.crc import a1_crc32
from a1_robot.lowlevel.layout import (
    KD_SCALE,
    KP_SCALE,
    LEVEL_FLAG_LOWLEVEL,
    LOWCMD_CRC_OFFSET,
    LOWCMD_CRC_WORDS,
    LOWCMD_DTYPE,
    LOWCMD_LENGTH,
    LOWSTATE_CRC_OFFSET,
    LOWSTATE_CRC_WORDS,
    LOWSTATE_DTYPE,
    LOWSTATE_LENGTH,
    NUM_LEGS,
    NUM_MOTOR_SLOTS,
    TAU_SCALE,
    field_byte_indices,
)
from a1_robot.lowlevel.messages import LowCmd, LowState

_HEADER = struct.Struct("<BHHIB")
_U32 = struct.Struct("<I")
_I16_MIN = -32768.0
_I16_MAX = 32767.0
_F32_MAX = float(np.finfo(np.float32).max)


class FrameErrorKind(enum.Enum):
    """Why a received frame was rejected (one counter each on both ends of the wire)."""

    LENGTH = "length"
    LEVEL_FLAG = "level_flag"
    CRC = "crc"


class FrameError(ValueError):
    """A received frame is not a valid frame of the expected type; never use its contents."""

    kind: FrameErrorKind


class FrameLengthError(FrameError):
    """The frame has the wrong number of bytes."""

    kind = FrameErrorKind.LENGTH


class LevelFlagError(FrameError):
    """The frame's levelFlag is not ``LEVEL_FLAG_LOWLEVEL`` (0xFF)."""

    kind = FrameErrorKind.LEVEL_FLAG


class CrcError(FrameError):
    """The frame's CRC does not match its contents (the SDK's ``RecvCRCError``)."""

    kind = FrameErrorKind.CRC


class MessageValueError(ValueError):
    """A message holds a value its wire field cannot carry; the message names the field."""


class CommandValueError(MessageValueError):
    """A LowCmd holds a value that must not be put on the wire (NaN, inf, out of range)."""


class StateValueError(MessageValueError):
    """A LowState holds a value that must not be put on the wire (NaN, inf, out of range)."""


_HEADER_FIELDS = ("level_flag", "comm_version", "robot_id", "sn", "bandwidth")
_HEADER_BITS = (8, 16, 16, 32, 8)


def _pack_header(
    buffer: bytearray, message: LowCmd | LowState, error: type[MessageValueError]
) -> None:
    """Write the header of ``message``; raise ``error`` naming a field out of its range."""
    values = [getattr(message, name) for name in _HEADER_FIELDS]
    try:
        _HEADER.pack_into(buffer, 0, *values)
    except struct.error:
        for name, bits, value in zip(_HEADER_FIELDS, _HEADER_BITS, values, strict=True):
            if not isinstance(value, int | np.integer) or not 0 <= value < 2**bits:
                raise error(
                    f"{type(message).__name__} {name} {value!r} is not an integer in "
                    f"0..{2**bits - 1}"
                ) from None
        raise


def _byte_field(
    message: LowCmd | LowState, name: str, dtype: type[np.integer], error: type[MessageValueError]
) -> np.ndarray:
    """Return the field ``name`` of ``message`` as a flat ``dtype`` array (see _byte_fields)."""
    values = getattr(message, name)
    if type(values) is np.ndarray and values.dtype == dtype:
        return values.ravel()
    return _byte_fields(message, (name,), dtype, error)


def _byte_fields(
    message: LowCmd | LowState,
    names: tuple[str, ...],
    dtype: type[np.integer],
    error: type[MessageValueError],
) -> np.ndarray:
    """Return the fields ``names`` of ``message`` as one flat array of ``dtype`` (u8 or i8).

    Raises:
        error: naming a field that is not integral or not within ``dtype``'s range.
    """
    arrays = [np.asarray(getattr(message, name)) for name in names]
    if all(a.dtype == dtype for a in arrays):
        return np.concatenate(arrays, axis=None)
    info = np.iinfo(dtype)
    for name, values in zip(names, arrays, strict=True):
        if values.dtype.kind not in "iub":
            raise error(f"{type(message).__name__} {name} must hold integers, got {values.dtype}")
        if values.size and not (info.min <= values.min() and values.max() <= info.max):
            raise error(
                f"{type(message).__name__} {name} holds values outside {info.min}..{info.max}"
            )
    return np.concatenate([a.astype(dtype) for a in arrays], axis=None)


def _raise_for_floats(
    message: LowCmd | LowState,
    names: tuple[str, ...],
    rows: list[np.ndarray] | np.ndarray,
    error: type[MessageValueError],
) -> NoReturn:
    """Raise ``error`` naming the fields whose ``rows`` are not float32-finite."""
    with np.errstate(invalid="ignore"):
        bad = [name for name, row in zip(names, rows, strict=True)
               if not np.abs(row).max(initial=0.0) <= _F32_MAX]  # also False for NaN
    raise error(f"{type(message).__name__} {bad} hold non-finite or float32-overflowing values")


def check_frame(frame: bytes | bytearray | memoryview, length: int) -> None:
    """Raise the :class:`FrameError` of ``frame`` if it is not a valid frame of ``length`` bytes.

    Args:
        frame: the received datagram.
        length: ``LOWCMD_LENGTH`` or ``LOWSTATE_LENGTH``.

    Raises:
        FrameLengthError, LevelFlagError, CrcError: checked in this order.
    """
    if len(frame) != length:
        raise FrameLengthError(f"frame has {len(frame)} bytes, expected {length}")
    if frame[0] != LEVEL_FLAG_LOWLEVEL:
        raise LevelFlagError(f"levelFlag is 0x{frame[0]:02X}, expected 0xFF")
    if length == LOWCMD_LENGTH:
        words, crc_offset = LOWCMD_CRC_WORDS, LOWCMD_CRC_OFFSET
    elif length == LOWSTATE_LENGTH:
        words, crc_offset = LOWSTATE_CRC_WORDS, LOWSTATE_CRC_OFFSET
    else:
        raise ValueError(f"no A1 frame has {length} bytes")
    stored = _U32.unpack_from(frame, crc_offset)[0]
    computed = a1_crc32(memoryview(frame)[: 4 * words])
    if computed != stored:
        raise CrcError(f"CRC 0x{stored:08X} in frame, 0x{computed:08X} computed")


def _seal(buffer: bytearray, words: int, crc_offset: int) -> bytes:
    _U32.pack_into(buffer, crc_offset, a1_crc32(memoryview(buffer)[: 4 * words]))
    return bytes(buffer)


def _clamp_i16(values: np.ndarray) -> np.ndarray:
    """Clamp scaled values in place to the i16 range (np.clip costs twice as much here)."""
    np.maximum(values, _I16_MIN, out=values)
    return np.minimum(values, _I16_MAX, out=values)


def _indices(frame_dtype: np.dtype, *paths: tuple[str, ...]) -> np.ndarray:
    return np.concatenate([field_byte_indices(frame_dtype, path) for path in paths])


# Each codec function moves all its fields with one fancy-index over these byte positions, the
# fields grouped by wire type; the comments give each group's slice of the gathered payload.
_CMD_BYTES = _indices(
    LOWCMD_DTYPE,
    ("motor", "q"), ("motor", "dq"),                            # f32[2, 20]   0:160
    ("motor", "tau"), ("motor", "kp"), ("motor", "kd"),         # i16[3, 20]   160:280
    ("motor", "mode"), ("led",), ("wireless_remote",),          # u8[20+12+40] 280:352
)
_STATE_BYTES = _indices(
    LOWSTATE_DTYPE,
    ("imu", "quaternion"), ("imu", "gyroscope"), ("imu", "accelerometer"), ("imu", "rpy"),
    ("motor", "q"), ("motor", "dq"), ("motor", "q_raw"), ("motor", "dq_raw"),  # f32[13+80] 0:372
    ("motor", "ddq"), ("motor", "tau_est"), ("motor", "ddq_raw"),
    ("foot_force",),                                            # i16[60 + 4]  372:500
    ("imu", "temperature"), ("motor", "temperature"),           # i8[1 + 20]   500:521
    ("motor", "mode"), ("wireless_remote",),                    # u8[20 + 40]  521:581
    ("tick",),                                                  # u32          581:585
)
_CMD_SCALES = np.array([[TAU_SCALE], [KP_SCALE], [KD_SCALE]])
_CMD_FIELDS = ("q", "dq", "tau", "kp", "kd")
_CMD_BYTE_FIELDS = ("mode", "led", "wireless_remote")
_STATE_FLOAT_FIELDS = (
    "imu_quaternion", "imu_gyroscope", "imu_accelerometer", "imu_rpy", "q", "dq", "q_raw",
    "dq_raw",
)
_STATE_SCALED_FIELDS = ("ddq", "tau_est", "ddq_raw", "foot_force")
_NUM_STATE_FLOATS = 13 + 4 * NUM_MOTOR_SLOTS
_NUM_STATE_SCALED = 3 * NUM_MOTOR_SLOTS + NUM_LEGS
_TICK_OFFSET = LOWSTATE_DTYPE.fields["tick"][1]


def encode_lowcmd(cmd: LowCmd) -> bytes:
    """Return the 610-byte wire frame of ``cmd``, CRC included.

    Raises:
        CommandValueError: naming the field, if a q, dq, tau, Kp or Kd value is not finite or
            exceeds float32, a mode, LED or remote byte is not an integer in 0..255, or a
            header field is not an integer within its range.
        ValueError: if an array does not have one element per motor slot (20), LED (4 x 3) or
            remote byte (40).
    """
    try:
        values = np.array((cmd.q, cmd.dq, cmd.tau, cmd.kp, cmd.kd), dtype=np.float64)
    except (TypeError, ValueError):
        values = None
    if values is None or values.shape != (len(_CMD_FIELDS), NUM_MOTOR_SLOTS):
        shapes = [np.shape(getattr(cmd, name)) for name in _CMD_FIELDS]
        raise ValueError(f"LowCmd q, dq, tau, kp, kd must be (20,) each, got shapes {shapes}")
    if not np.abs(values).max() <= _F32_MAX:  # also False for NaN
        _raise_for_floats(cmd, _CMD_FIELDS, values, CommandValueError)
    # Scaling by a power of two commutes with rounding to float32, and so does clamping to
    # bounds that float32 holds exactly: this is the SDK's int16(float32(x) * scale), clamped.
    _clamp_i16(np.multiply(values[2:], _CMD_SCALES, out=values[2:]))
    values32 = values.astype("<f4")
    small = [_byte_field(cmd, name, np.uint8, CommandValueError) for name in _CMD_BYTE_FIELDS]
    if [a.size for a in small] != [NUM_MOTOR_SLOTS, 12, 40]:
        raise ValueError("LowCmd mode, led, wireless_remote must have 20, 4 x 3 and 40 elements")
    payload = np.concatenate((
        values32[:2].view(np.uint8).ravel(), values32[2:].astype("<i2").view(np.uint8).ravel(),
        *small,
    ))
    buffer = bytearray(LOWCMD_LENGTH)
    np.frombuffer(buffer, dtype=np.uint8)[_CMD_BYTES] = payload
    _pack_header(buffer, cmd, CommandValueError)
    return _seal(buffer, LOWCMD_CRC_WORDS, LOWCMD_CRC_OFFSET)


def decode_lowcmd(frame: bytes | bytearray | memoryview) -> LowCmd:
    """Return the command carried by a received LowCmd frame (the robot's side of the wire).

    Raises:
        FrameLengthError, LevelFlagError, CrcError: the frame is invalid.
    """
    check_frame(frame, LOWCMD_LENGTH)
    level_flag, comm_version, robot_id, sn, bandwidth = _HEADER.unpack_from(frame, 0)
    payload = np.frombuffer(frame, dtype=np.uint8)[_CMD_BYTES]
    with np.errstate(invalid="ignore"):  # a signalling NaN is data here (module docstring)
        floats = payload[0:160].view("<f4").reshape(2, NUM_MOTOR_SLOTS).astype(np.float64)
    scaled = payload[160:280].view("<i2").reshape(3, NUM_MOTOR_SLOTS) / _CMD_SCALES
    return LowCmd(
        q=floats[0],
        dq=floats[1],
        tau=scaled[0],
        kp=scaled[1],
        kd=scaled[2],
        mode=payload[280:300],
        led=payload[300:312].reshape(NUM_LEGS, 3),
        wireless_remote=payload[312:352],
        level_flag=level_flag,
        comm_version=comm_version,
        robot_id=robot_id,
        sn=sn,
        bandwidth=bandwidth,
    )


def encode_lowstate(state: LowState) -> bytes:
    """Return the 771-byte wire frame of ``state``, CRC included (the robot's side of the wire).

    ``tau_est`` is clamped to the i16 range and truncated like the command torques; ``ddq``,
    ``ddq_raw`` and ``foot_force`` are clamped to the i16 range and truncated; ``footForceEst``
    is sent as zeros and ``tick`` modulo 2**32.

    Raises:
        StateValueError: naming the field, if a float or scaled field (``tau_est``, ``ddq``,
            ``foot_force`` too) holds a non-finite or float32-overflowing value, a temperature
            is not an integer in -128..127, a mode or remote byte not an integer in 0..255, a
            header field not an integer within its range, or ``tick`` not an integer.
        ValueError: if a group of arrays has the wrong number of elements.
    """
    try:
        values = np.concatenate((
            state.imu_quaternion, state.imu_gyroscope, state.imu_accelerometer, state.imu_rpy,
            state.q, state.dq, state.q_raw, state.dq_raw,
            state.ddq, np.multiply(state.tau_est, TAU_SCALE), state.ddq_raw, state.foot_force,
        ), dtype=np.float64)
    except ValueError:
        values = np.zeros(0)
    if values.size != _NUM_STATE_FLOATS + _NUM_STATE_SCALED:
        raise ValueError("LowState arrays must be IMU 4 + 3 + 3 + 3, motors (20,), feet (4,)")
    if not np.abs(values).max() <= _F32_MAX:  # also False for NaN
        names = _STATE_FLOAT_FIELDS + _STATE_SCALED_FIELDS
        rows = [np.asarray(getattr(state, n), dtype=np.float64) for n in names]
        rows[names.index("tau_est")] *= TAU_SCALE  # as it was checked
        _raise_for_floats(state, names, rows, StateValueError)
    imu_temperature = state.imu_temperature
    if not isinstance(imu_temperature, int | np.integer) or not -128 <= imu_temperature <= 127:
        raise StateValueError(
            f"LowState imu_temperature {imu_temperature!r} is not an integer in -128..127"
        )
    small = (
        np.array((imu_temperature & 0xFF,), dtype=np.uint8),
        _byte_field(state, "motor_temperature", np.int8, StateValueError).view(np.uint8),
        _byte_field(state, "mode", np.uint8, StateValueError),
        _byte_field(state, "wireless_remote", np.uint8, StateValueError),
    )
    if tuple(a.size for a in small) != (1, NUM_MOTOR_SLOTS, NUM_MOTOR_SLOTS, 40):
        raise ValueError("LowState motor_temperature, mode, wireless_remote must be 20, 20, 40")
    if not isinstance(state.tick, int | np.integer):
        raise StateValueError(f"LowState tick {state.tick!r} is not an integer")
    floats, scaled = values[:_NUM_STATE_FLOATS], values[_NUM_STATE_FLOATS:]
    payload = np.concatenate((
        floats.astype("<f4").view(np.uint8),
        _clamp_i16(scaled).astype("<f4").astype("<i2").view(np.uint8),
        *small,
    ))
    buffer = bytearray(LOWSTATE_LENGTH)
    np.frombuffer(buffer, dtype=np.uint8)[_STATE_BYTES[: payload.size]] = payload
    _pack_header(buffer, state, StateValueError)
    _U32.pack_into(buffer, _TICK_OFFSET, int(state.tick) & 0xFFFFFFFF)
    return _seal(buffer, LOWSTATE_CRC_WORDS, LOWSTATE_CRC_OFFSET)


def decode_lowstate(frame: bytes | bytearray | memoryview) -> LowState:
    """Return the state carried by a received LowState frame (the PC's side of the wire).

    Raises:
        FrameLengthError, LevelFlagError, CrcError: the frame is invalid.
    """
    check_frame(frame, LOWSTATE_LENGTH)
    level_flag, comm_version, robot_id, sn, bandwidth = _HEADER.unpack_from(frame, 0)
    payload = np.frombuffer(frame, dtype=np.uint8)[_STATE_BYTES]
    with np.errstate(invalid="ignore"):  # a signalling NaN is data here (module docstring)
        floats = payload[0:372].view("<f4").astype(np.float64)
    i16 = payload[372:500].view("<i2")
    temperatures = payload[500:521].view(np.int8)
    return LowState(
        imu_quaternion=floats[0:4],
        imu_gyroscope=floats[4:7],
        imu_accelerometer=floats[7:10],
        imu_rpy=floats[10:13],
        q=floats[13:33],
        dq=floats[33:53],
        q_raw=floats[53:73],
        dq_raw=floats[73:93],
        ddq=i16[0:20],
        tau_est=i16[20:40] / TAU_SCALE,
        ddq_raw=i16[40:60],
        foot_force=i16[60:64],
        imu_temperature=int(temperatures[0]),
        motor_temperature=temperatures[1:21],
        mode=payload[521:541],
        wireless_remote=payload[541:581],
        tick=int(payload[581:585].view("<u4")[0]),
        level_flag=level_flag,
        comm_version=comm_version,
        robot_id=robot_id,
        sn=sn,
        bandwidth=bandwidth,
    )
