"""Test support: random but CRC-valid frames for robustness tests of any LowCmd consumer.

A frame from :func:`crc_valid_random_lowcmd_frame` passes every frame check (length, levelFlag,
CRC), so a consumer cannot drop it as corrupt: only its values are garbage, which is what a
buggy or hostile sender produces. Consumers must apply such a command safely or refuse it.
Deterministic for a seeded generator, so a failing frame can be reproduced.
"""

from __future__ import annotations

import numpy as np

from a1_robot.lowlevel.crc import a1_crc32
from a1_robot.lowlevel.layout import (
    LEVEL_FLAG_LOWLEVEL,
    LOWCMD_CRC_OFFSET,
    LOWCMD_CRC_WORDS,
    LOWCMD_DTYPE,
    LOWCMD_LENGTH,
    NUM_MOTOR_SLOTS,
    field_byte_indices,
)
from a1_robot.lowlevel.messages import MODE_OFF, MODE_SERVO, POS_STOP_F, VEL_STOP_F

SPECIAL_TARGETS = np.array(
    [np.inf, -np.inf, 3.4e38, -1e20, 2.1e9, -2.1e9, 1e5, -3e3, POS_STOP_F, VEL_STOP_F, 0.0],
    dtype=np.float32,
)
"""Position/velocity targets that stress a consumer: infinities, huge values below and beyond
``POS_STOP_F``/``VEL_STOP_F``, the stop values themselves, zero."""

NAN_FRAME_PROBABILITY = 0.05
"""Share of frames with a NaN in one random q or dq slot (a command to refuse)."""

ANY_BYTE_MODE_PROBABILITY = 0.05
"""Share of motor modes replaced by an arbitrary byte."""

_UNKNOWN_MODE = 0x05
_MODE_CHOICES = np.array([MODE_SERVO, MODE_SERVO, MODE_SERVO, MODE_OFF, _UNKNOWN_MODE],
                         dtype=np.uint8)
_NORMAL_ANGLE_RAD = 3.0


def crc_valid_random_lowcmd_frame(rng: np.random.Generator) -> bytes:
    """Return a LowCmd wire frame that passes length, levelFlag and CRC and carries garbage.

    q and dq: per slot a normal angle (uniform within +-3), a random float32 bit pattern (NaN,
    inf, denormals, huge) or one of :data:`SPECIAL_TARGETS`; in 5 % of frames one random slot
    holds a NaN. tau, Kp, Kd: any i16, negative gains included. Modes: mostly servo, else off
    or unknown, 5 % any byte. Header, LEDs, remote and the uncovered bytes: random.

    Args:
        rng: the random source; seed it so a failure reproduces.
    """
    frame = bytearray(rng.bytes(LOWCMD_LENGTH))
    frame[0] = LEVEL_FLAG_LOWLEVEL
    wire = np.frombuffer(frame, dtype=np.uint8)
    count = 2 * NUM_MOTOR_SLOTS
    targets = rng.uniform(-_NORMAL_ANGLE_RAD, _NORMAL_ANGLE_RAD, count).astype(np.float32)
    kind = rng.integers(0, 4, count)  # 0, 3: normal angle; 1: any bit pattern; 2: special
    targets[kind == 1] = rng.integers(0, 2**32, int(np.sum(kind == 1)), dtype=np.uint32).view(
        np.float32
    )
    targets[kind == 2] = rng.choice(SPECIAL_TARGETS, int(np.sum(kind == 2)))
    if rng.random() < NAN_FRAME_PROBABILITY:
        targets[int(rng.integers(0, count))] = np.nan
    wire[field_byte_indices(LOWCMD_DTYPE, ("motor", "q"))] = targets[:NUM_MOTOR_SLOTS].view(
        np.uint8
    )
    wire[field_byte_indices(LOWCMD_DTYPE, ("motor", "dq"))] = targets[NUM_MOTOR_SLOTS:].view(
        np.uint8
    )
    modes = rng.choice(_MODE_CHOICES, NUM_MOTOR_SLOTS)
    modes[rng.random(NUM_MOTOR_SLOTS) < ANY_BYTE_MODE_PROBABILITY] = rng.integers(0, 256)
    wire[field_byte_indices(LOWCMD_DTYPE, ("motor", "mode"))] = modes
    covered = bytes(frame[: 4 * LOWCMD_CRC_WORDS])
    frame[LOWCMD_CRC_OFFSET:LOWCMD_LENGTH] = a1_crc32(covered).to_bytes(4, "little")
    return bytes(frame)
