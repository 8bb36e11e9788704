"""The fuzz-frame generator: every frame passes the frame checks, values cover the garbage cases."""

import numpy as np

from a1_robot.lowlevel import (
    LOWCMD_LENGTH,
    MODE_OFF,
    MODE_SERVO,
    POS_STOP_F,
    check_frame,
    decode_lowcmd,
)
from a1_robot.lowlevel.fuzzing import crc_valid_random_lowcmd_frame


def frames(seed: int, count: int) -> list[bytes]:
    rng = np.random.default_rng(seed)
    return [crc_valid_random_lowcmd_frame(rng) for _ in range(count)]


def test_every_frame_passes_length_level_flag_and_crc():
    for frame in frames(1, 500):
        assert len(frame) == LOWCMD_LENGTH
        check_frame(frame, LOWCMD_LENGTH)
        decode_lowcmd(frame)


def test_a_seed_reproduces_the_frames_and_another_seed_does_not():
    assert frames(5, 20) == frames(5, 20)
    assert frames(5, 20) != frames(6, 20)


def test_the_values_cover_the_cases_a_consumer_must_survive():
    cmds = [decode_lowcmd(frame) for frame in frames(2, 1000)]
    targets = np.array([np.concatenate([c.q, c.dq]) for c in cmds])
    nan_frames = np.isnan(targets).any(axis=1).mean()
    assert 0.05 < nan_frames < 0.15  # 5 % explicit NaN, ~4 % from random bit patterns
    assert np.isinf(targets).any() and (np.abs(targets[np.isfinite(targets)]) > 1e9).any()
    assert (targets == float(np.float32(POS_STOP_F))).any()
    assert (np.abs(targets[np.isfinite(targets)]) <= 3.0).mean() > 0.4  # mostly normal angles
    modes = np.concatenate([c.mode for c in cmds])
    assert (modes == MODE_SERVO).mean() > 0.5 and (modes == MODE_OFF).any()
    assert len(np.unique(modes)) > 10  # arbitrary bytes too
    assert any((c.kp < 0).any() or (c.kd < 0).any() for c in cmds)
