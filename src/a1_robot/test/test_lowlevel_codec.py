"""The codec's own rules: CRC, clamping and truncation, rejection of bad frames, fuzzing."""

from __future__ import annotations

import struct
import warnings

import numpy as np
import pytest

from a1_robot.lowlevel import (
    MODE_OFF,
    NUM_MOTOR_SLOTS,
    POS_STOP_F,
    VEL_STOP_F,
    CommandValueError,
    CrcError,
    FrameError,
    FrameErrorKind,
    FrameLengthError,
    LevelFlagError,
    LowCmd,
    LowState,
    MessageValueError,
    StateValueError,
    a1_crc32,
    a1_crc32_reference,
    check_frame,
    decode_lowcmd,
    decode_lowstate,
    encode_lowcmd,
    encode_lowstate,
)
from a1_robot.lowlevel.layout import LOWCMD_DTYPE, LOWSTATE_DTYPE, field_byte_indices


def random_cmd(rng: np.random.Generator) -> LowCmd:
    return LowCmd(
        mode=rng.integers(0, 256, NUM_MOTOR_SLOTS).astype(np.uint8),
        q=rng.uniform(-3, 3, NUM_MOTOR_SLOTS),
        dq=rng.uniform(-20, 20, NUM_MOTOR_SLOTS),
        tau=rng.uniform(-40, 40, NUM_MOTOR_SLOTS),
        kp=rng.uniform(0, 300, NUM_MOTOR_SLOTS),
        kd=rng.uniform(0, 10, NUM_MOTOR_SLOTS),
        comm_version=int(rng.integers(0, 2**16)),
        robot_id=int(rng.integers(0, 2**16)),
        sn=int(rng.integers(0, 2**32)),
        bandwidth=int(rng.integers(0, 256)),
        led=rng.integers(0, 256, (4, 3)).astype(np.uint8),
        wireless_remote=rng.integers(0, 256, 40).astype(np.uint8),
    )


def random_state(rng: np.random.Generator) -> LowState:
    quaternion = rng.normal(size=4)
    return LowState(
        imu_quaternion=quaternion / np.linalg.norm(quaternion),
        imu_gyroscope=rng.normal(size=3),
        imu_accelerometer=rng.normal(size=3) * 10,
        imu_rpy=rng.uniform(-3, 3, 3),
        imu_temperature=int(rng.integers(-128, 128)),
        mode=rng.integers(0, 256, NUM_MOTOR_SLOTS).astype(np.uint8),
        q=rng.uniform(-3, 3, NUM_MOTOR_SLOTS),
        dq=rng.uniform(-20, 20, NUM_MOTOR_SLOTS),
        ddq=rng.integers(-3000, 3000, NUM_MOTOR_SLOTS),
        tau_est=rng.uniform(-40, 40, NUM_MOTOR_SLOTS),
        q_raw=rng.uniform(-3, 3, NUM_MOTOR_SLOTS),
        dq_raw=rng.uniform(-20, 20, NUM_MOTOR_SLOTS),
        ddq_raw=rng.integers(-3000, 3000, NUM_MOTOR_SLOTS),
        motor_temperature=rng.integers(-128, 128, NUM_MOTOR_SLOTS),
        foot_force=rng.integers(-32768, 32768, 4),
        tick=int(rng.integers(0, 2**32)),
        wireless_remote=rng.integers(0, 256, 40).astype(np.uint8),
    )


def cmd_with(**motor_values: float) -> LowCmd:
    cmd = LowCmd()
    for name, value in motor_values.items():
        getattr(cmd, name)[0] = value
    return cmd


# --- CRC -----------------------------------------------------------------------------------------

def test_crc_matches_the_documented_test_vector():
    words = [1, 2, 3, 0xDEADBEEF, 0x80000000, 0, 0xFFFFFFFF, 12345]
    assert a1_crc32_reference(words) == 0x2FE2ABFD
    assert a1_crc32(struct.pack("<8I", *words)) == 0x2FE2ABFD


@pytest.mark.parametrize("num_words", [0, 1, 2, 7, 151, 191])
def test_fast_crc_equals_the_sdk_bit_loop(num_words):
    rng = np.random.default_rng(num_words)
    for _ in range(3):
        data = rng.integers(0, 256, 4 * num_words, dtype=np.uint8).tobytes()
        words = struct.unpack(f"<{num_words}I", data)
        assert a1_crc32(data) == a1_crc32_reference(words)


def test_crc_refuses_partial_words():
    with pytest.raises(ValueError, match="whole u32 words"):
        a1_crc32(b"\x00" * 603)


def test_field_byte_indices_agree_with_the_structured_dtype():
    rng = np.random.default_rng(0)
    for dtype, path, wire_type in (
        (LOWCMD_DTYPE, ("motor", "q"), "<f4"),
        (LOWCMD_DTYPE, ("motor", "kd"), "<i2"),
        (LOWSTATE_DTYPE, ("imu", "rpy"), "<f4"),
        (LOWSTATE_DTYPE, ("motor", "ddq_raw"), "<i2"),
        (LOWSTATE_DTYPE, ("tick",), "<u4"),
    ):
        raw = rng.integers(0, 256, dtype.itemsize, dtype=np.uint8)
        record = np.frombuffer(raw.tobytes(), dtype=dtype)[0]
        want = record[path[0]] if len(path) == 1 else record[path[0]][path[1]]
        got = raw[field_byte_indices(dtype, path)].view(wire_type)
        np.testing.assert_array_equal(got, np.ravel(want))
    with pytest.raises(KeyError):
        field_byte_indices(LOWCMD_DTYPE, ("motor", "tauEst"))


# --- round trips, scaling, clamping --------------------------------------------------------------

def test_default_command_is_the_sdk_init_cmd_data():
    cmd = decode_lowcmd(encode_lowcmd(LowCmd()))
    assert cmd.level_flag == 0xFF
    np.testing.assert_array_equal(cmd.mode, np.full(20, 0x0A))
    np.testing.assert_array_equal(cmd.q, np.full(20, POS_STOP_F))
    np.testing.assert_array_equal(cmd.dq, np.full(20, VEL_STOP_F))
    for gains in (cmd.tau, cmd.kp, cmd.kd):
        np.testing.assert_array_equal(gains, np.zeros(20))


def test_lowcmd_round_trip_is_exact_up_to_float32_and_one_count():
    rng = np.random.default_rng(1)
    for _ in range(50):
        sent = random_cmd(rng)
        got = decode_lowcmd(encode_lowcmd(sent))
        np.testing.assert_array_equal(got.mode, sent.mode)
        np.testing.assert_array_equal(got.q, sent.q.astype(np.float32))
        np.testing.assert_array_equal(got.dq, sent.dq.astype(np.float32))
        for name, scale in (("tau", 256), ("kp", 32), ("kd", 16)):
            np.testing.assert_array_equal(
                getattr(got, name), np.trunc(getattr(sent, name) * scale) / scale
            )
        np.testing.assert_array_equal(got.led, sent.led)
        np.testing.assert_array_equal(got.wireless_remote, sent.wireless_remote)
        assert (got.comm_version, got.robot_id, got.sn, got.bandwidth) == (
            sent.comm_version, sent.robot_id, sent.sn, sent.bandwidth
        )


def test_lowstate_round_trip_is_exact_up_to_float32_and_one_count():
    rng = np.random.default_rng(2)
    for _ in range(50):
        sent = random_state(rng)
        got = decode_lowstate(encode_lowstate(sent))
        for name in ("imu_quaternion", "imu_gyroscope", "imu_accelerometer", "imu_rpy", "q",
                     "dq", "q_raw", "dq_raw"):
            want = getattr(sent, name).astype(np.float32)
            np.testing.assert_array_equal(getattr(got, name), want, name)
        np.testing.assert_array_equal(got.tau_est, np.trunc(sent.tau_est * 256) / 256)
        for name in ("mode", "ddq", "ddq_raw", "motor_temperature", "foot_force",
                     "wireless_remote"):
            np.testing.assert_array_equal(getattr(got, name), getattr(sent, name), name)
        assert got.imu_temperature == sent.imu_temperature
        assert got.tick == sent.tick


@pytest.mark.parametrize(
    ("name", "value", "expected"),
    [
        ("tau", 200.0, 32767 / 256), ("tau", -200.0, -128.0), ("tau", 1e30, 32767 / 256),
        ("kp", 5000.0, 32767 / 32), ("kp", -5000.0, -1024.0),
        ("kd", 1e6, 32767 / 16), ("kd", -3000.0, -2048.0),
    ],
)
def test_out_of_range_gains_and_torques_are_clamped_never_wrapped(name, value, expected):
    got = getattr(decode_lowcmd(encode_lowcmd(cmd_with(**{name: value}))), name)[0]
    assert got == expected
    assert np.sign(got) == np.sign(value)


def test_scaled_fields_truncate_toward_zero_after_rounding_to_float32():
    cmd = LowCmd()
    cmd.tau[:4] = [1.5 / 256, -1.5 / 256, -0.9 / 256, 1 / 256 - 1e-12]
    got = decode_lowcmd(encode_lowcmd(cmd)).tau[:4] * 256
    # trunc, not floor or round; the last one is 1/256 once rounded to float32, as in the SDK
    np.testing.assert_array_equal(got, [1, -1, 0, 1])


def test_lowstate_integer_fields_are_clamped():
    state = LowState(foot_force=np.array([40000, -40000, 5, -5]))
    state.tau_est[0] = 500.0
    got = decode_lowstate(encode_lowstate(state))
    np.testing.assert_array_equal(got.foot_force, [32767, -32768, 5, -5])
    assert got.tau_est[0] == 32767 / 256


@pytest.mark.parametrize("name", ["q", "dq", "tau", "kp", "kd"])
@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf, 1e39])
def test_garbage_command_values_are_refused(name, value):
    with pytest.raises(CommandValueError, match=name):
        encode_lowcmd(cmd_with(**{name: value}))


def test_integer_byte_fields_of_any_integer_dtype_are_encoded_when_in_range():
    rng = np.random.default_rng(4)
    sent = random_cmd(rng)
    wide = random_cmd(np.random.default_rng(4))
    wide.mode = sent.mode.astype(np.int64)
    wide.led = sent.led.astype(np.int64)
    wide.wireless_remote = sent.wireless_remote.tolist()
    assert encode_lowcmd(wide) == encode_lowcmd(sent)
    state = random_state(rng)
    wide_state = LowState(**{name: getattr(state, name) for name in LowState.__slots__})
    wide_state.mode = state.mode.astype(np.int64)
    wide_state.motor_temperature = state.motor_temperature.astype(np.int64)
    wide_state.imu_temperature = np.int64(state.imu_temperature)
    assert encode_lowstate(wide_state) == encode_lowstate(state)


@pytest.mark.parametrize("name", ["mode", "led", "wireless_remote"])
@pytest.mark.parametrize("bad", [-1, 256, 1000, 2.0])
def test_byte_fields_out_of_range_or_not_integers_are_refused_naming_them(name, bad):
    cmd = LowCmd()
    values = np.asarray(getattr(cmd, name)).astype(np.int64 if isinstance(bad, int) else float)
    values.flat[-1] = bad
    setattr(cmd, name, values)
    with pytest.raises(CommandValueError, match=name):
        encode_lowcmd(cmd)


@pytest.mark.parametrize(
    ("name", "bad"),
    [("level_flag", 256), ("level_flag", -1), ("comm_version", 2**16), ("robot_id", -5),
     ("sn", 2**32), ("bandwidth", 300), ("bandwidth", 1.5)],
)
def test_header_fields_out_of_range_are_refused_naming_them(name, bad):
    with pytest.raises(CommandValueError, match=name):
        encode_lowcmd(LowCmd(**{name: bad}))
    with pytest.raises(StateValueError, match=name):
        encode_lowstate(LowState(**{name: bad}))


@pytest.mark.parametrize(
    ("name", "index", "value"),
    [("tau_est", 3, np.nan), ("tau_est", 0, np.inf), ("foot_force", 2, np.nan),
     ("ddq", 1, -np.inf), ("q", 5, np.nan), ("imu_accelerometer", 2, np.inf),
     ("imu_quaternion", 0, 1e39)],
)
def test_a_state_value_the_wire_cannot_carry_is_refused_naming_it(name, index, value):
    # a NaN tau_est used to become an arbitrary i16 (0 here) without a word
    state = LowState()
    values = np.asarray(getattr(state, name), dtype=np.float64).copy()
    values[index] = value
    setattr(state, name, values)
    with pytest.raises(StateValueError, match=f"'{name}'"):
        encode_lowstate(state)


@pytest.mark.parametrize(
    ("name", "bad"),
    [("imu_temperature", 128), ("imu_temperature", 20.5),
     ("motor_temperature", np.full(20, -129)), ("mode", np.full(20, 256)),
     ("wireless_remote", np.full(40, -1)), ("tick", 1.5)],
)
def test_state_integer_fields_out_of_range_are_refused_naming_them(name, bad):
    with pytest.raises(StateValueError, match=name):
        encode_lowstate(LowState(**{name: bad}))


def test_value_errors_are_one_family():
    assert issubclass(CommandValueError, MessageValueError)
    assert issubclass(StateValueError, MessageValueError)
    assert issubclass(MessageValueError, ValueError)


@pytest.mark.parametrize("bits", [0x7F800001, 0x7FA00000, 0xFF800001, 0x7FC00000, 0x7F800000])
def test_frames_carrying_signalling_nans_decode_without_warnings(bits):
    # a valid CRC over a float32 NaN/inf bit pattern: decoded as data, no RuntimeWarning
    cmd_frame = bytearray(encode_lowcmd(LowCmd()))
    q0 = field_byte_indices(LOWCMD_DTYPE, ("motor", "q"))[:4]
    cmd_frame[q0[0] : q0[-1] + 1] = struct.pack("<I", bits)
    cmd_frame[606:610] = struct.pack("<I", a1_crc32(bytes(cmd_frame[:604])))
    state_frame = bytearray(encode_lowstate(LowState()))
    gyro0 = field_byte_indices(LOWSTATE_DTYPE, ("imu", "gyroscope"))[:4]
    state_frame[gyro0[0] : gyro0[-1] + 1] = struct.pack("<I", bits)
    state_frame[767:771] = struct.pack("<I", a1_crc32(bytes(state_frame[:764])))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        q = decode_lowcmd(bytes(cmd_frame)).q[0]
        gyro = decode_lowstate(bytes(state_frame)).imu_gyroscope[0]
    for value in (q, gyro):
        assert np.isinf(value) if bits == 0x7F800000 else np.isnan(value)


def test_wrong_shapes_are_refused():
    cmd = LowCmd()
    cmd.q = np.zeros(12)
    with pytest.raises(ValueError, match="shape"):
        encode_lowcmd(cmd)
    cmd = LowCmd()
    cmd.mode = np.zeros(12, dtype=np.uint8)
    with pytest.raises(ValueError, match="mode"):
        encode_lowcmd(cmd)
    state = LowState()
    state.foot_force = np.zeros(3)
    with pytest.raises(ValueError, match="feet"):
        encode_lowstate(state)


def test_decoded_arrays_do_not_alias_the_frame():
    frame = bytearray(encode_lowcmd(cmd_with(q=1.0)))
    cmd = decode_lowcmd(frame)
    frame[:] = bytes(len(frame))
    assert cmd.q[0] == 1.0


# --- rejection -----------------------------------------------------------------------------------

@pytest.mark.parametrize(
    ("decode", "valid"),
    [(decode_lowcmd, encode_lowcmd(LowCmd())), (decode_lowstate, encode_lowstate(LowState()))],
    ids=["lowcmd", "lowstate"],
)
def test_wrong_length_level_flag_and_crc_raise_typed_errors(decode, valid):
    for frame in (valid[:-1], valid + b"\x00", b"", valid[:4], valid * 2):
        with pytest.raises(FrameLengthError) as error:
            decode(frame)
        assert error.value.kind is FrameErrorKind.LENGTH
    bad_flag = bytearray(valid)
    bad_flag[0] = 0xEE
    with pytest.raises(LevelFlagError):
        decode(bytes(bad_flag))
    for position in (1, 10, 100, len(valid) - 8, len(valid) - 1):
        flipped = bytearray(valid)
        flipped[position] ^= 0x10
        with pytest.raises(CrcError) as error:
            decode(bytes(flipped))
        assert error.value.kind is FrameErrorKind.CRC


def test_level_flag_is_checked_even_with_a_correct_crc():
    with pytest.raises(LevelFlagError):
        decode_lowcmd(encode_lowcmd(LowCmd(level_flag=0x00)))
    with pytest.raises(LevelFlagError):
        decode_lowstate(encode_lowstate(LowState(level_flag=0xEE)))


def test_the_two_uncovered_lowcmd_bytes_do_not_affect_the_crc():
    frame = bytearray(encode_lowcmd(LowCmd()))
    frame[604:606] = b"\xAB\xCD"  # not covered by the SDK's CRC (151 words = bytes 0..603)
    decode_lowcmd(bytes(frame))


def test_a_frame_of_the_other_type_is_rejected():
    with pytest.raises(FrameLengthError):
        decode_lowstate(encode_lowcmd(LowCmd()))
    with pytest.raises(FrameLengthError):
        decode_lowcmd(encode_lowstate(LowState()))
    with pytest.raises(ValueError, match="no A1 frame"):
        check_frame(b"\xff" * 100, 100)


def test_fuzzed_frames_only_ever_raise_frame_errors():
    rng = np.random.default_rng(3)
    valid_cmd = encode_lowcmd(random_cmd(rng))
    valid_state = encode_lowstate(random_state(rng))
    covered = {valid_cmd: 604, valid_state: 764}  # bytes the CRC covers
    accepted = 0
    for i in range(10_000):
        kind = i % 4
        if kind == 0:  # random bytes of a random length around both frame sizes
            frame = rng.integers(0, 256, int(rng.integers(0, 900)), dtype=np.uint8).tobytes()
        elif kind == 1:  # truncated or extended valid frames
            base = valid_cmd if i % 8 < 4 else valid_state
            cut = int(rng.integers(0, len(base) + 10))
            frame = (base + rng.bytes(10))[:cut]
        else:  # valid frames with 1..8 CRC-covered bytes changed, the first byte kept at 0xFF
            base = valid_cmd if kind == 2 else valid_state
            frame = bytearray(base)
            for position in rng.integers(1, covered[base], int(rng.integers(1, 9))):
                frame[position] ^= int(rng.integers(1, 256))
            frame = bytes(frame)
        for decode in (decode_lowcmd, decode_lowstate):
            try:
                decode(frame)
            except FrameError:
                continue
            assert frame in covered, "a corrupted frame was accepted"
            accepted += 1
    assert accepted < 100  # only the few exact cuts at the full length


def test_the_uncovered_lowstate_bytes_do_not_affect_the_crc():
    frame = bytearray(encode_lowstate(LowState()))
    frame[764:767] = b"\x01\x02\x03"
    decode_lowstate(bytes(frame))


def test_mode_off_command_round_trips():
    cmd = LowCmd()
    cmd.mode[:12] = MODE_OFF
    np.testing.assert_array_equal(decode_lowcmd(encode_lowcmd(cmd)).mode[:12], np.zeros(12))
