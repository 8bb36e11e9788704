"""The A1 low-level UDP protocol (SDK v3.2 - v3.3.4): frame layout, CRC, messages, codec.

Shared by both ends of the wire: the PD node and the simulator. See ``A1_LOWLEVEL.md``.
"""

from a1_robot.lowlevel.codec import (
    CommandValueError,
    CrcError,
    FrameError,
    FrameErrorKind,
    FrameLengthError,
    LevelFlagError,
    MessageValueError,
    StateValueError,
    check_frame,
    decode_lowcmd,
    decode_lowstate,
    encode_lowcmd,
    encode_lowstate,
)
from a1_robot.lowlevel.crc import a1_crc32, a1_crc32_reference
from a1_robot.lowlevel.layout import (
    LEVEL_FLAG_LOWLEVEL,
    LOWCMD_LENGTH,
    LOWSTATE_LENGTH,
    NUM_LEGS,
    NUM_MOTOR_SLOTS,
)
from a1_robot.lowlevel.messages import (
    MODE_OFF,
    MODE_SERVO,
    POS_STOP_F,
    VEL_STOP_F,
    LowCmd,
    LowState,
)

__all__ = [
    "LEVEL_FLAG_LOWLEVEL",
    "LOWCMD_LENGTH",
    "LOWSTATE_LENGTH",
    "MODE_OFF",
    "MODE_SERVO",
    "NUM_LEGS",
    "NUM_MOTOR_SLOTS",
    "POS_STOP_F",
    "VEL_STOP_F",
    "CommandValueError",
    "CrcError",
    "FrameError",
    "FrameErrorKind",
    "FrameLengthError",
    "LevelFlagError",
    "LowCmd",
    "LowState",
    "MessageValueError",
    "StateValueError",
    "a1_crc32",
    "a1_crc32_reference",
    "check_frame",
    "decode_lowcmd",
    "decode_lowstate",
    "encode_lowcmd",
    "encode_lowstate",
]
