"""The CDR codec against rclpy's own (de)serialization of the same messages."""

import math
import random

import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sc_interfaces.msg import ControllerState, CurrentCommand, DriveState, PwmCommand
from sc_runtime import cdr
from sensor_msgs.msg import JointState

RNG = random.Random(7)
STAMPS = [0, 200_000, 2_999_800_000, 1_234_567_890_123]


def _r():
    return RNG.uniform(-1e3, 1e3)


def _aligned_and_zero_padded(data: bytes) -> bool:
    return len(data) % 4 == 0 and data[:4] == cdr.ENCAPSULATION


@pytest.mark.parametrize("stamp", STAMPS)
def test_drive_state(stamp):
    values = tuple(_r() for _ in range(10))
    data = cdr.encode_drive_state(stamp, values, True, 2)
    msg = deserialize_message(data, DriveState)
    assert (msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec) == stamp
    assert (msg.i_a, msg.i_b, msg.i_c, msg.electrical_angle, msg.rotor_speed, msg.dc_bus_voltage, msg.v_a,
            msg.v_b, msg.v_c, msg.torque) == values
    assert msg.position_tick is True and msg.fault == 2 and msg.fault_reason == ""
    assert _aligned_and_zero_padded(data) and len(data) == 112
    assert cdr.decode_drive_state(data) == (stamp, values, True, 2)
    # What rclpy serialises decodes the same (its padding bytes are not zeroed, its length not padded).
    assert cdr.decode_drive_state(serialize_message(msg)) == (stamp, values, True, 2)


@pytest.mark.parametrize("stamp", STAMPS)
def test_pwm_current_clock(stamp):
    duties = (RNG.random(), RNG.random(), RNG.random())
    pwm = deserialize_message(cdr.encode_pwm(stamp, *duties), PwmCommand)
    assert (pwm.duty_a, pwm.duty_b, pwm.duty_c) == duties
    assert cdr.decode_pwm(serialize_message(pwm)) == (stamp, duties)
    cmd = deserialize_message(cdr.encode_current_command(stamp, 4.5, -0.25), CurrentCommand)
    assert (cmd.iq_ref, cmd.id_ref) == (4.5, -0.25)
    assert cdr.decode_current_command(serialize_message(cmd)) == (stamp, 4.5, -0.25)
    clock = deserialize_message(cdr.encode_clock(stamp), Clock)
    assert clock.clock.sec * 10**9 + clock.clock.nanosec == stamp
    assert all(_aligned_and_zero_padded(d) for d in (cdr.encode_pwm(stamp, *duties), cdr.encode_clock(stamp)))


@pytest.mark.parametrize("names", [["crank_joint", "slider_joint"], ["a"], ["abc", "de", "fghij"]])
def test_joint_state(names):
    n = len(names)
    encode = cdr.joint_state_encoder(names)
    pos, vel, eff = ([_r() for _ in range(n)] for _ in range(3))
    data = encode(2_000_000, pos, vel, eff)
    msg = deserialize_message(data, JointState)
    assert list(msg.name) == names and list(msg.position) == pos and list(msg.velocity) == vel
    assert list(msg.effort) == eff and _aligned_and_zero_padded(data)
    assert cdr.decode_joint_state(data) == (2_000_000, names, tuple(pos), tuple(vel))
    assert cdr.decode_joint_state(serialize_message(msg)) == (2_000_000, names, tuple(pos), tuple(vel))


@pytest.mark.parametrize("mode", ["robust", "adaptive", ""])
def test_controller_state(mode):
    values = tuple(_r() for _ in range(16))
    data = cdr.encode_controller_state(5_000_000, cdr.ControllerStateFields(mode, *values))
    msg = deserialize_message(data, ControllerState)
    fields = ("target_position", "target_crank_angle", "crank_angle", "slider_position", "error", "error_rate",
              "sliding_surface", "beta_hat", "gamma_hat", "iq_ref_unsaturated", "iq_ref", "lambda_e", "k_gain",
              "eta_beta", "eta_gamma", "current_limit")
    assert msg.mode == mode and tuple(getattr(msg, f) for f in fields) == values


def test_malformed_bytes_are_refused():
    good = cdr.encode_drive_state(0, (math.nan,) * 10, False, 0)
    for bad in (good[:20], b"\x00\x00" + good[2:], good[:4] + b"\xff" * 12):
        with pytest.raises((cdr.CdrError, Exception)):
            cdr.decode_drive_state(bad)


@pytest.mark.parametrize("reason", ["", "x", "ab", "abc", "abcd", "pwm commands stopped for 0.4 ms: zero voltage"])
def test_drive_state_fault_reason(reason):
    values = tuple(_r() for _ in range(10))
    data = cdr.encode_drive_state(1_000_200_000, values, False, 1, reason)
    msg = deserialize_message(data, DriveState)
    assert msg.fault == 1 and msg.fault_reason == reason and msg.position_tick is False
    assert msg.torque == values[9]
    assert _aligned_and_zero_padded(data)
    assert cdr.decode_drive_state(data) == (1_000_200_000, values, False, 1)
    assert cdr.decode_drive_fault(data) == (1, reason)
    assert cdr.decode_drive_fault(serialize_message(msg)) == (1, reason)


def test_joint_state_decoder_reads_its_encoders_layout_and_nothing_else():
    names = ["crank_joint", "slider_joint"]
    decode = cdr.joint_state_decoder(names)
    data = cdr.joint_state_encoder(names)(1_234_000_000, (4.8, 0.35), (1.0, 0.1), (0.5, 2.0))
    assert decode(data) == (1_234_000_000, (4.8, 0.35), (1.0, 0.1)) == tuple(
        v for i, v in enumerate(cdr.decode_joint_state(data)) if i != 1)
    msg = deserialize_message(data, JointState)
    msg.header.frame_id = "base"  # any other layout: None, the general decoder reads it
    other = [serialize_message(msg), data[:-8], b"\x01\x01" + data[2:],
             cdr.joint_state_encoder(["crank_joint", "slider_jointX"])(0, (1.0, 2.0), (3.0, 4.0), (5.0, 6.0))]
    assert [decode(d) for d in other] == [None] * 4


@pytest.mark.parametrize("frame_id", ["", "base_link"])
def test_the_hot_decoders_read_the_nodes_layout_at_once_and_any_other_in_full(frame_id):
    """With an empty frame_id (what the nodes write) a drive state, PWM command or current command is read by one
    struct call, with another the general way: the same values either way, as rclpy serialised them."""
    for stamp in STAMPS:
        values = tuple(_r() for _ in range(10))
        state = DriveState(i_a=values[0], i_b=values[1], i_c=values[2], electrical_angle=values[3],
                           rotor_speed=values[4], dc_bus_voltage=values[5], v_a=values[6], v_b=values[7],
                           v_c=values[8], torque=values[9], position_tick=bool(stamp % 2), fault=3,
                           fault_reason="a reason" if stamp else "")
        pwm, current = PwmCommand(duty_a=0.1, duty_b=0.5, duty_c=0.9), CurrentCommand(iq_ref=_r(), id_ref=_r())
        for message in (state, pwm, current):
            message.header.stamp.sec, message.header.stamp.nanosec = divmod(stamp, 10**9)
            message.header.frame_id = frame_id
        assert cdr.decode_drive_state(serialize_message(state)) == (stamp, values, bool(stamp % 2), 3)
        assert cdr.decode_pwm(serialize_message(pwm)) == (stamp, (0.1, 0.5, 0.9))
        assert cdr.decode_current_command(serialize_message(current)) == (stamp, current.iq_ref, current.id_ref)
    for short in (cdr.encode_drive_state(0, values, True, 0)[:101], cdr.encode_pwm(0, 0.1, 0.2, 0.3)[:43]):
        with pytest.raises((cdr.CdrError, ValueError)):
            (cdr.decode_drive_state if len(short) > 50 else cdr.decode_pwm)(short)


@pytest.mark.parametrize("values", [[], [("k", "v")], [("x" * i, "y" * (7 - i)) for i in range(8)],
                                    [("/drive/pwm_command received", "15001"), ("fault reason", "")]])
@pytest.mark.parametrize("level", [DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR])
def test_diagnostic_status(values, level):
    """A component's /diagnostics as rclpy reads it: every string's alignment after strings of every length."""
    message = "waiting for 1 subscriber(s) of /drive/state (have 0), ünïcode" if values else ""
    data = cdr.encode_diagnostic_status(12, 345_678_901, ord(level), "axis1/plant_node", message,
                                        "slider_crank_drive", values)
    expected = DiagnosticArray(status=[DiagnosticStatus(level=level, name="axis1/plant_node", message=message,
                                                        hardware_id="slider_crank_drive",
                                                        values=[KeyValue(key=k, value=v) for k, v in values])])
    expected.header.stamp.sec, expected.header.stamp.nanosec = 12, 345_678_901
    assert _aligned_and_zero_padded(data)
    assert deserialize_message(data, DiagnosticArray) == expected
    assert len(data) - len(serialize_message(expected)) in range(4)  # the same but for the final padding


def test_diagnostic_array_decoded():
    """Every status of an array as rclpy writes it (strings of every length, so every alignment), and bytes that are
    not one refused with CdrError."""
    statuses = [DiagnosticStatus(level=bytes([i % 3]), name="n" * i, message="m" * (5 - i), hardware_id="h" * (i % 4),
                                 values=[KeyValue(key="k" * j, value="ä" * (i + j)) for j in range(i)])
                for i in range(6)]
    array = DiagnosticArray(status=statuses)
    array.header.stamp.sec, array.header.stamp.nanosec, array.header.frame_id = 3, 4, "frame"
    stamp, decoded = cdr.decode_diagnostic_array(serialize_message(array))
    assert stamp == 3 * 10**9 + 4
    assert decoded == [(ord(s.level), s.name, s.message, s.hardware_id, [(kv.key, kv.value) for kv in s.values])
                       for s in statuses]
    data = cdr.encode_diagnostic_status(0, 0, 2, "plant_node", "tripped", "h", [("fault", "3")])
    assert cdr.decode_diagnostic_array(data)[1] == [(2, "plant_node", "tripped", "h", [("fault", "3")])]
    for bad in (data[:-12], b"\x00\x00" + data[2:], data[:4], b""):
        with pytest.raises(cdr.CdrError):
            cdr.decode_diagnostic_array(bad)
