"""Fuzzed CAN input: decoding fails with nothing but ProtocolError, lets no bad frame through."""

from __future__ import annotations

import math

import can
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from steertune_ros.canbus.protocol import (ProtocolError, SteeringProtocol, counter_delta,
                                           crc8_sae_j1850)

PROTO = SteeringProtocol()
FUZZ = settings(max_examples=300, derandomize=True, deadline=None,
                suppress_health_check=[HealthCheck.too_slow])

frames = st.builds(
    lambda arb, data, ext, rtr, err: can.Message(arbitration_id=arb, data=data,
                                                 is_extended_id=ext, is_remote_frame=rtr,
                                                 is_error_frame=err, timestamp=1.0),
    st.one_of(st.sampled_from([PROTO.angle_frame_id, PROTO.valve_frame_id]),
              st.integers(0, 0x7FF)),
    st.binary(min_size=0, max_size=8), st.booleans(), st.booleans(), st.booleans())


@FUZZ
@given(frames)
def test_decode_angle_accepts_only_valid_frames(msg):
    try:
        sample = PROTO.decode_angle(msg)
    except ProtocolError as exc:
        assert exc.reason
        return
    # Whatever passes is a well-formed angle frame: right ID, 8 bytes, CRC, finite, in range.
    assert msg.arbitration_id == PROTO.angle_frame_id and len(msg.data) == 8
    assert crc8_sae_j1850(bytes(msg.data[:7])) == msg.data[7]
    low, high = PROTO.angle_limits
    assert math.isfinite(sample.angle) and low <= sample.angle <= high
    assert 0 <= sample.counter <= 255


@FUZZ
@given(frames)
def test_decode_valve_accepts_only_valid_frames(msg):
    try:
        fields = PROTO.decode_valve(msg)
    except ProtocolError as exc:
        assert exc.reason
        return
    assert msg.arbitration_id == PROTO.valve_frame_id and len(msg.data) == 8
    assert crc8_sae_j1850(bytes(msg.data[:7])) == msg.data[7]
    assert math.isfinite(fields.current_ma)


@FUZZ
@given(st.floats(-3.2, 3.2), st.integers(0, 255), st.integers(0, 7), st.integers(0, 7))
def test_single_bit_flip_never_decodes_to_another_angle(angle, counter, byte, bit):
    msg = PROTO.encode_angle(angle, counter, timestamp=0.0)
    data = bytearray(msg.data)
    data[byte] ^= 1 << bit
    flipped = can.Message(arbitration_id=msg.arbitration_id, data=bytes(data),
                          is_extended_id=msg.is_extended_id, timestamp=0.0)
    try:
        PROTO.decode_angle(flipped)
    except ProtocolError:
        return
    raise AssertionError("a corrupted frame was accepted")


@FUZZ
@given(st.integers(0, 255), st.integers(0, 255))
def test_counter_delta_is_the_forward_distance(prev, new):
    delta = counter_delta(prev, new)
    assert 0 <= delta <= 255 and (prev + delta) % 256 == new
