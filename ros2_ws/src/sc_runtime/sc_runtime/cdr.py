"""CDR encoding and decoding of the hot messages, without rclpy's message conversion.

The lock-step loop publishes and takes ~14 000 messages per simulated second; converting
each between Python objects and C structures costs tens of microseconds. These functions
write the bytes the middleware itself puts on the wire (XCDR1 little endian, encapsulation
0x0001, zero padding, the payload padded to a multiple of 4) and read them back with one
``struct`` call each. Layouts: std_msgs/Header = int32 sec, uint32 nanosec, string frame_id
(uint32 length incl. NUL, bytes, NUL); float64 aligned to 8 from the end of the 4-byte
encapsulation header. Only an empty frame_id is written; any frame_id is read.
"""

from __future__ import annotations

import struct
from typing import NamedTuple

ENCAPSULATION = b"\x00\x01\x00\x00"  # CDR little endian
NS = 1_000_000_000


class CdrError(ValueError):
    """Bytes that are not the expected message."""


class DriveSample(NamedTuple):
    """The float64 fields of sc_interfaces/DriveState, in message order."""

    i_a: float  # [A]
    i_b: float  # [A]
    i_c: float  # [A]
    electrical_angle: float  # [rad]
    rotor_speed: float  # [rad/s]
    dc_bus_voltage: float  # [V]
    v_a: float  # applied over the previous period [V]
    v_b: float  # [V]
    v_c: float  # [V]
    torque: float  # [N m]


class ControllerStateFields(NamedTuple):
    """The fields of sc_interfaces/ControllerState after its header, in message order."""

    mode: str
    target_position: float  # [m]
    target_crank_angle: float  # [rad]
    crank_angle: float  # [rad]
    slider_position: float  # [m]
    error: float  # [rad]
    error_rate: float  # [rad/s]
    sliding_surface: float  # [rad/s]
    beta_hat: float
    gamma_hat: float  # [A]
    iq_ref_unsaturated: float  # [A]
    iq_ref: float  # [A]
    lambda_e: float  # [1/s]
    k_gain: float  # [A s/rad]
    eta_beta: float
    eta_gamma: float
    current_limit: float  # [A]


def _pad(n: int, align: int) -> int:
    return (-n) % align


_HEADER = "<4siII1s"  # encapsulation, sec, nanosec, frame_id length (1), NUL  -> body offset 13
_DRIVE_STATE = struct.Struct(_HEADER + "3x10d?B2xI1s3x")
_DRIVE_STATE_HEAD = struct.Struct(_HEADER + "3x10d?B2xI")  # ... up to the fault_reason length
_PWM = struct.Struct(_HEADER + "3x3d")
_CURRENT = struct.Struct(_HEADER + "3x2d")
_CLOCK = struct.Struct("<4siI")
_JOINTS_PREFIX = struct.Struct(_HEADER + "3xI")  # ... + number of names
# The same messages read at once when their frame_id is empty (what the nodes write): the stamp, then the fields.
_EMPTY_FRAME_ID = b"\x01\x00\x00\x00\x00"  # bytes 12..16: frame_id's length 1 and its NUL
_DRIVE_STATE_READ = struct.Struct("<4xiI8x10d?B")  # ... up to the fault (the fault_reason read apart)
_PWM_READ = struct.Struct("<4xiI8x3d")
_CURRENT_READ = struct.Struct("<4xiI8x2d")


def _stamp(stamp_ns: int) -> tuple[int, int]:
    return stamp_ns // NS, stamp_ns % NS


def encode_drive_state(stamp_ns: int, values: DriveSample, position_tick: bool, fault: int,
                       fault_reason: str = "") -> bytes:
    """sc_interfaces/DriveState (a :class:`DriveSample` or the same ten floats in that order); empty frame_id."""
    if not fault_reason:
        return _DRIVE_STATE.pack(ENCAPSULATION, *_stamp(stamp_ns), 1, b"\0", *values, position_tick, fault, 1, b"\0")
    raw = fault_reason.encode() + b"\0"
    head = _DRIVE_STATE_HEAD.pack(ENCAPSULATION, *_stamp(stamp_ns), 1, b"\0", *values, position_tick, fault, len(raw))
    return head + raw + b"\0" * _pad(len(head) + len(raw), 4)


def encode_pwm(stamp_ns: int, duty_a: float, duty_b: float, duty_c: float) -> bytes:
    """sc_interfaces/PwmCommand."""
    return _PWM.pack(ENCAPSULATION, *_stamp(stamp_ns), 1, b"\0", duty_a, duty_b, duty_c)


def encode_current_command(stamp_ns: int, iq_ref: float, id_ref: float) -> bytes:
    """sc_interfaces/CurrentCommand."""
    return _CURRENT.pack(ENCAPSULATION, *_stamp(stamp_ns), 1, b"\0", iq_ref, id_ref)


def encode_clock(stamp_ns: int) -> bytes:
    """rosgraph_msgs/Clock."""
    return _CLOCK.pack(ENCAPSULATION, *_stamp(stamp_ns))


def _string_sequence(strings: list[str], offset: int) -> tuple[bytes, int]:
    """CDR of a string[] body (after its count) starting at body ``offset``; return (bytes, new offset)."""
    out = bytearray()
    for text in strings:
        raw = text.encode() + b"\0"
        pad = _pad(offset, 4)
        out += b"\0" * pad + struct.pack("<I", len(raw)) + raw
        offset += pad + 4 + len(raw)
    return bytes(out), offset


_COUNT = struct.Struct("<I")


def _append_string(out: bytearray, text: str) -> None:
    """A CDR string at the end of ``out`` (a message so far, encapsulation included: its body starts at byte 4)."""
    raw = text.encode() + b"\0"
    out += b"\0" * _pad(len(out), 4)  # (the encapsulation's 4 bytes keep the body's alignment)
    out += _COUNT.pack(len(raw))
    out += raw


def encode_diagnostic_status(sec: int, nanosec: int, level: int, name: str, message: str, hardware_id: str,
                             values: list[tuple[str, str]]) -> bytes:
    """diagnostic_msgs/DiagnosticArray of one DiagnosticStatus (empty frame_id; ``values``: its key-values). A
    component's /diagnostics: rclpy's conversion of ~20 KeyValue objects took 0.1-0.25 ms here, a 5 kHz period."""
    out = bytearray(struct.pack("<4siI", ENCAPSULATION, sec, nanosec))
    _append_string(out, "")  # header.frame_id
    out += b"\0" * _pad(len(out), 4)
    out += struct.pack("<IB", 1, level)
    for text in (name, message, hardware_id):
        _append_string(out, text)
    out += b"\0" * _pad(len(out), 4)
    out += _COUNT.pack(len(values))
    for key, value in values:
        _append_string(out, key)
        _append_string(out, value)
    out += b"\0" * _pad(len(out), 4)
    return bytes(out)


class DiagnosticFields(NamedTuple):
    """One diagnostic_msgs/DiagnosticStatus of a DiagnosticArray."""

    level: int
    name: str
    message: str
    hardware_id: str
    values: list[tuple[str, str]]  # (key, value)


def _read_count(data: bytes, offset: int) -> tuple[int, int]:
    """The uint32 at (or aligned after) ``offset`` of a message (its encapsulation included: offsets from byte 0, whose
    alignment is the body's), the offset after it."""
    offset += _pad(offset, 4)
    if offset + 4 > len(data):
        raise CdrError("message too short")
    return _COUNT.unpack_from(data, offset)[0], offset + 4


def _read_string(data: bytes, offset: int, what: str = "a string") -> tuple[str, int]:
    """The CDR string at (or aligned after) ``offset`` (as :func:`_read_count`), the offset after it."""
    length, offset = _read_count(data, offset)
    if length < 1 or offset + length > len(data):
        raise CdrError(f"bad {what}")
    return data[offset:offset + length - 1].decode(errors="replace"), offset + length


def decode_diagnostic_array(data: bytes) -> tuple[int, list[DiagnosticFields]]:
    """(stamp [ns], the statuses) of a diagnostic_msgs/DiagnosticArray in little-endian CDR (CdrError for any other
    bytes). The drive's faults are read from /diagnostics in real time: rclpy's conversion took ~0.1 ms a message."""
    if data[:4] != ENCAPSULATION:
        raise CdrError("not little-endian CDR")
    try:
        sec, nanosec = struct.unpack_from("<iI", data, 4)
        _, offset = _read_string(data, 12)  # header.frame_id
        count, offset = _read_count(data, offset)
        statuses = []
        for _ in range(count):
            level = data[offset]
            name, offset = _read_string(data, offset + 1)
            message, offset = _read_string(data, offset)
            hardware_id, offset = _read_string(data, offset)
            n_values, offset = _read_count(data, offset)
            values = []
            for _ in range(n_values):
                key, offset = _read_string(data, offset)
                value, offset = _read_string(data, offset)
                values.append((key, value))
            statuses.append(DiagnosticFields(level, name, message, hardware_id, values))
    except (struct.error, IndexError) as error:  # (a header or a level byte past the end)
        raise CdrError(f"not a DiagnosticArray: {error}") from None
    return sec * NS + nanosec, statuses


def _joint_state_layout(names: list[str]) -> tuple[bytes, struct.Struct]:
    """(the bytes from frame_id to the last name, the struct of the three sequences) of a sensor_msgs/JointState
    with an empty frame_id and these names."""
    n = len(names)
    names_bytes, offset = _string_sequence(names, 20)  # body offset after header (16) and the count (4)
    pieces = []
    for _ in range(3):  # position, velocity, effort: uint32 count (aligned 4), float64[] (aligned 8)
        pad4 = _pad(offset, 4)
        offset += pad4 + 4
        pad8 = _pad(offset, 8)
        offset += pad8 + 8 * n
        pieces.append(f"{pad4}xI{pad8}x{n}d" if n else f"{pad4}xI")
    tail = _pad(offset, 4)
    body = struct.Struct("<" + "".join(pieces) + (f"{tail}x" if tail else ""))
    return _JOINTS_PREFIX.pack(ENCAPSULATION, 0, 0, 1, b"\0", n)[12:] + names_bytes, body


def joint_state_encoder(names: list[str]):
    """A function (stamp_ns, positions, velocities, efforts) -> sensor_msgs/JointState bytes for fixed names."""
    n = len(names)
    prefix, body = _joint_state_layout(names)
    stamp = struct.Struct("<4siI")

    def encode(stamp_ns: int, positions, velocities, efforts) -> bytes:
        return stamp.pack(ENCAPSULATION, *_stamp(stamp_ns)) + prefix + body.pack(n, *positions, n, *velocities,
                                                                                  n, *efforts)

    return encode


def joint_state_decoder(names: list[str]):
    """A function bytes -> (stamp [ns], positions, velocities) for a JointState of exactly the layout that
    :func:`joint_state_encoder` writes for ``names`` (one comparison and one ``struct`` call), or None for
    any other bytes (then :func:`decode_joint_state` reads them)."""
    n = len(names)
    prefix, body = _joint_state_layout(names)
    start, end = 12, 12 + len(prefix)
    size = end + body.size
    stamp = struct.Struct("<iI")

    def decode(data: bytes) -> tuple[int, tuple[float, ...], tuple[float, ...]] | None:
        if len(data) != size or data[start:end] != prefix or data[:2] != b"\x00\x01":
            return None
        values = body.unpack_from(data, end)
        if values[0] != n or values[n + 1] != n:
            return None
        sec, nanosec = stamp.unpack_from(data, 4)
        return sec * NS + nanosec, values[1:n + 1], values[n + 2:2 * n + 2]

    return decode


def encode_controller_state(stamp_ns: int, fields: ControllerStateFields) -> bytes:
    """sc_interfaces/ControllerState."""
    mode, values = fields[0], fields[1:]
    raw = mode.encode() + b"\0"
    offset = 16 + 4 + len(raw)  # body: header (16 with the empty frame_id padded to 16), length, text
    pad = _pad(offset, 8)
    return (struct.pack(_HEADER + "3xI", ENCAPSULATION, *_stamp(stamp_ns), 1, b"\0", len(raw)) + raw
            + b"\0" * pad + struct.pack(f"<{len(values)}d", *values))


def _header(data: bytes) -> tuple[int, int]:
    """(stamp [ns], body offset just after frame_id) of a message that starts with std_msgs/Header."""
    if data[:2] != b"\x00\x01":
        raise CdrError("not little-endian CDR")
    sec, nanosec, length = struct.unpack_from("<iII", data, 4)
    end = 4 + 12 + length
    if length < 1 or end > len(data):
        raise CdrError("bad frame_id")
    return sec * NS + nanosec, end - 4


def _doubles(data: bytes, body_offset: int, count: int) -> tuple[tuple[float, ...], int]:
    body_offset += _pad(body_offset, 8)
    end = 4 + body_offset + 8 * count
    if end > len(data):
        raise CdrError("message too short")
    return struct.unpack_from(f"<{count}d", data, 4 + body_offset), body_offset + 8 * count


def decode_drive_state(data: bytes) -> tuple[int, DriveSample, bool, int]:
    """(stamp [ns], DriveSample, position_tick, fault) of sc_interfaces/DriveState bytes."""
    if len(data) >= _DRIVE_STATE_READ.size and data[12:17] == _EMPTY_FRAME_ID and data[:2] == b"\x00\x01":
        values = _DRIVE_STATE_READ.unpack_from(data)
        return values[0] * NS + values[1], DriveSample._make(values[2:12]), values[12], values[13]
    stamp, off = _header(data)
    values, off = _doubles(data, off, 10)
    if 4 + off + 2 > len(data):
        raise CdrError("message too short")
    return stamp, DriveSample._make(values), data[4 + off] != 0, data[4 + off + 1]


def decode_drive_fault(data: bytes) -> tuple[int, str]:
    """(fault, fault_reason) of sc_interfaces/DriveState bytes."""
    _, off = _header(data)
    off += _pad(off, 8) + 80 + 2  # ten float64, position_tick, fault
    if 4 + off + 4 > len(data):
        raise CdrError("message too short")
    fault = data[4 + off - 1]
    reason, _ = _read_string(data, 4 + off, "fault_reason")
    return fault, reason


def decode_pwm(data: bytes) -> tuple[int, tuple[float, float, float]]:
    """(stamp [ns], (duty_a, duty_b, duty_c)) of sc_interfaces/PwmCommand bytes."""
    if len(data) >= _PWM_READ.size and data[12:17] == _EMPTY_FRAME_ID and data[:2] == b"\x00\x01":
        sec, nanosec, *duties = _PWM_READ.unpack_from(data)
        return sec * NS + nanosec, tuple(duties)
    stamp, off = _header(data)
    values, _ = _doubles(data, off, 3)
    return stamp, values


def decode_current_command(data: bytes) -> tuple[int, float, float]:
    """(stamp [ns], iq_ref, id_ref) of sc_interfaces/CurrentCommand bytes."""
    if len(data) >= _CURRENT_READ.size and data[12:17] == _EMPTY_FRAME_ID and data[:2] == b"\x00\x01":
        sec, nanosec, iq_ref, id_ref = _CURRENT_READ.unpack_from(data)
        return sec * NS + nanosec, iq_ref, id_ref
    stamp, off = _header(data)
    (iq_ref, id_ref), _ = _doubles(data, off, 2)
    return stamp, iq_ref, id_ref


def decode_joint_state(data: bytes) -> tuple[int, list[str], tuple[float, ...], tuple[float, ...]]:
    """(stamp [ns], names, positions, velocities) of sensor_msgs/JointState bytes."""
    stamp, off = _header(data)
    count, at = _read_count(data, 4 + off)
    names = []
    for _ in range(count):
        name, at = _read_string(data, at, "joint name")
        names.append(name)
    sequences = []
    for _ in range(2):  # position, velocity
        n, at = _read_count(data, at)
        values, off = _doubles(data, at - 4, n)
        at = 4 + off
        sequences.append(values)
    return stamp, names, sequences[0], sequences[1]
