"""Tests for steertune_ros.canbus.protocol (DBC, CRC, counter, encode/decode)."""

import math
import struct
from pathlib import Path

import can
import cantools
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from steertune_ros.canbus.protocol import (
    AngleSample,
    ProtocolError,
    SteeringProtocol,
    ValveFrameFields,
    counter_delta,
    crc8_sae_j1850,
    default_dbc_path,
)

DBC = Path(__file__).resolve().parents[2] / "config" / "steering.dbc"
HYP = settings(max_examples=60, derandomize=True, deadline=None)


@pytest.fixture(scope="module")
def proto():
    return SteeringProtocol()


@pytest.fixture(scope="module")
def db():
    return cantools.database.load_file(str(DBC), strict=True)


def crc8_polydiv(data: bytes) -> int:
    """CRC-8/SAE-J1850 by GF(2) long division of the whole message as one integer.

    Init 0xFF on a non-reflected CRC is the same as XOR-ing 0xFF into the first byte;
    the remainder of M(x) * x^8 mod (x^8 + x^4 + x^3 + x^2 + 1) is then XOR-ed with 0xFF.
    """
    if not data:
        return 0xFF ^ 0xFF  # empty message: register keeps init, then xorout
    msg = bytearray(data)
    msg[0] ^= 0xFF
    m = int.from_bytes(bytes(msg), "big") << 8
    g = 0x11D
    for shift in range(m.bit_length() - 9, -1, -1):
        if m >> (shift + 8) & 1:
            m ^= g << shift
    return m ^ 0xFF


# --- CRC ---------------------------------------------------------------------------------
def test_crc_check_value():
    assert crc8_sae_j1850(b"123456789") == 0x4B


@pytest.mark.parametrize("hexdata, crc", [
    # AUTOSAR SWS CRC Library, 8-bit SAE J1850 test vectors
    ("00000000", 0x59),
    ("F20183", 0x37),
    ("0FAA0055", 0x79),
    ("00FF5511", 0xB8),
    ("332255AABBCCDDEEFF", 0xCB),
    ("926B55", 0x8C),
    ("FFFFFFFF", 0x74),
])
def test_crc_autosar_vectors(hexdata, crc):
    assert crc8_sae_j1850(bytes.fromhex(hexdata)) == crc


@HYP
@given(st.binary(min_size=0, max_size=32))
def test_crc_matches_polynomial_division(data):
    assert crc8_sae_j1850(data) == crc8_polydiv(data)


@HYP
@given(st.binary(min_size=1, max_size=16))
def test_crc_residue(data):
    # Appending the CRC leaves the catalogue residue 0xC4 in the register (0xC4 ^ xorout).
    assert crc8_sae_j1850(data + bytes([crc8_sae_j1850(data)])) == 0xC4 ^ 0xFF


@pytest.mark.parametrize("bad", ["123", 5, None, [1, 2]])
def test_crc_rejects_non_bytes(bad):
    with pytest.raises(TypeError):
        crc8_sae_j1850(bad)


# --- counter -------------------------------------------------------------------------------
@pytest.mark.parametrize("prev, new, delta", [
    (5, 5, 0), (0, 1, 1), (254, 255, 1), (255, 0, 1), (255, 3, 4), (10, 138, 128),
    (10, 139, 129), (10, 9, 255),
])
def test_counter_delta(prev, new, delta):
    assert counter_delta(prev, new) == delta
    assert (prev + counter_delta(prev, new)) % 256 == new


@pytest.mark.parametrize("prev, new", [(-1, 0), (0, 256), (1.0, 2), (True, 2), (0, "1")])
def test_counter_delta_rejects(prev, new):
    with pytest.raises(ProtocolError) as err:
        counter_delta(prev, new)
    assert err.value.reason == "out_of_range"


# --- the DBC meets the specification ------------------------------------------------------
def test_dbc_layout(db, proto):
    angle = db.get_message_by_name("ArticulationAngle")
    valve = db.get_message_by_name("ValveCommand")
    assert (angle.frame_id, valve.frame_id) == (0x181, 0x201)
    assert (proto.angle_frame_id, proto.valve_frame_id) == (0x181, 0x201)
    for m in (angle, valve):
        assert m.length == 8 and not m.is_extended_frame and m.cycle_time == 10
        assert all(s.byte_order == "little_endian" for s in m.signals)
        assert m.comment
    assert angle.senders == ["AngleSensor"]
    assert "ValveDriver" in valve.get_signal_by_name("ValveCurrent").receivers
    a = angle.get_signal_by_name("Angle")
    assert a.is_signed and a.unit == "rad" and a.scale <= 1e-5
    assert (2 ** (a.length - 1) - 1) * a.scale >= 3.2
    assert proto.angle_limits[0] <= -3.2 and proto.angle_limits[1] >= 3.2
    assert proto.angle_resolution == pytest.approx(a.scale)
    c = valve.get_signal_by_name("ValveCurrent")
    assert c.is_signed and c.length == 16 and c.unit == "mA"
    assert c.scale == pytest.approx(0.1)
    assert proto.valve_current_limits == pytest.approx((-3276.8, 3276.7))
    assert proto.status_choices == {0: "OK", 1: "INIT", 2: "FAULT"}
    assert proto.angle_cycle_time == pytest.approx(0.01)
    assert valve.get_signal_by_name("ValveEnable").length == 1
    assert db.dbc is not None


def test_default_dbc_path_source_checkout(monkeypatch):
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)
    assert default_dbc_path() == DBC


def test_default_dbc_path_installed_layout(tmp_path, monkeypatch):
    prefix = tmp_path / "install"
    (prefix / "share" / "ament_index" / "resource_index" / "packages").mkdir(parents=True)
    (prefix / "share" / "ament_index" / "resource_index" / "packages" / "steertune_ros").touch()
    cfg = prefix / "share" / "steertune_ros" / "config"
    cfg.mkdir(parents=True)
    (cfg / "steering.dbc").write_text(DBC.read_text())
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(prefix))
    assert default_dbc_path() == cfg / "steering.dbc"
    assert SteeringProtocol().dbc_path == cfg / "steering.dbc"


# --- angle frame ---------------------------------------------------------------------------
def independent_angle_bytes(angle, status, counter):
    """Bytes of the shipped layout, built with struct (not cantools)."""
    body = struct.pack("<iBBB", round(angle / 1e-6), status, counter, 0)
    return body + bytes([crc8_polydiv(body)])


@pytest.mark.parametrize("angle", [0.0, 0.5, -0.5, 1e-6, -1e-6, 0.7853981, 3.2, -3.2, 3.1415926])
@pytest.mark.parametrize("status", [0, 1])
def test_angle_roundtrip(proto, angle, status):
    msg = proto.encode_angle(angle, counter=200, status=status, timestamp=12.5)
    assert msg.arbitration_id == 0x181 and not msg.is_extended_id and msg.dlc == 8
    assert bytes(msg.data) == independent_angle_bytes(angle, status, 200)
    sample = proto.decode_angle(msg)
    assert isinstance(sample, AngleSample)
    assert sample.angle == pytest.approx(angle, abs=0.5e-6 + 1e-12)
    assert (sample.status, sample.counter, sample.timestamp) == (status, 200, 12.5)


@HYP
@given(st.floats(-3.2, 3.2), st.integers(0, 255))
def test_angle_roundtrip_property(angle, counter):
    proto = SteeringProtocol()
    sample = proto.decode_angle(proto.encode_angle(angle, counter, timestamp=0.0))
    assert abs(sample.angle - angle) <= 0.5 * proto.angle_resolution + 1e-12
    assert sample.counter == counter


def test_encode_angle_default_timestamp(proto):
    assert proto.encode_angle(0.1, 0).timestamp > 1e9  # wall clock


def raw_angle_frame(body: bytes, *, crc=None, arbitration_id=0x181, extended=False):
    crc = crc8_polydiv(body) if crc is None else crc
    return can.Message(arbitration_id=arbitration_id, is_extended_id=extended,
                       data=body + bytes([crc]), timestamp=1.0)


@pytest.mark.parametrize("msg, reason", [
    (raw_angle_frame(struct.pack("<iBBB", 1000, 0, 1, 0), arbitration_id=0x182), "unknown_id"),
    (raw_angle_frame(struct.pack("<iBBB", 1000, 0, 1, 0), extended=True), "unknown_id"),
    (can.Message(arbitration_id=0x181, is_extended_id=False, data=b"\0" * 7), "bad_dlc"),
    (can.Message(arbitration_id=0x181, is_extended_id=False, data=b""), "bad_dlc"),
    (raw_angle_frame(struct.pack("<iBBB", 1000, 0, 1, 0), crc=0x00), "bad_crc"),
    (raw_angle_frame(struct.pack("<iBBB", 1000, 2, 1, 0)), "status_fault"),
    (raw_angle_frame(struct.pack("<iBBB", 1000, 3, 1, 0)), "out_of_range"),
    (raw_angle_frame(struct.pack("<iBBB", 3_200_001, 0, 1, 0)), "out_of_range"),
    (raw_angle_frame(struct.pack("<iBBB", -3_200_001, 0, 1, 0)), "out_of_range"),
    (raw_angle_frame(struct.pack("<iBBB", 2**31 - 1, 0, 1, 0)), "out_of_range"),
    (can.Message(arbitration_id=0x181, is_extended_id=False, is_remote_frame=True, dlc=8),
     "decode_error"),
    ("not a message", "decode_error"),
])
def test_decode_angle_rejects(proto, msg, reason):
    with pytest.raises(ProtocolError) as err:
        proto.decode_angle(msg)
    assert err.value.reason == reason
    assert isinstance(err.value, ValueError)


def test_decode_angle_limit_values_accepted(proto):
    for raw in (3_200_000, -3_200_000):
        sample = proto.decode_angle(raw_angle_frame(struct.pack("<iBBB", raw, 0, 9, 0)))
        assert sample.angle == pytest.approx(raw * 1e-6)


@pytest.mark.parametrize("bit", range(64))
def test_every_single_bit_error_is_detected(proto, bit):
    msg = proto.encode_angle(0.25, 17, timestamp=0.0)
    data = bytearray(msg.data)
    data[bit // 8] ^= 1 << (bit % 8)
    bad = can.Message(arbitration_id=msg.arbitration_id, is_extended_id=False, data=bytes(data))
    with pytest.raises(ProtocolError) as err:
        proto.decode_angle(bad)
    assert err.value.reason == "bad_crc"


def test_check_crc_disabled_accepts_bad_crc():
    proto = SteeringProtocol(check_crc=False)
    sample = proto.decode_angle(raw_angle_frame(struct.pack("<iBBB", 1000, 0, 1, 0), crc=0))
    assert sample.angle == pytest.approx(1e-3)


@pytest.mark.parametrize("kwargs, reason", [
    (dict(angle=math.nan, counter=0), "not_finite"),
    (dict(angle=math.inf, counter=0), "not_finite"),
    (dict(angle=3.2000001, counter=0), "out_of_range"),
    (dict(angle=-4.0, counter=0), "out_of_range"),
    (dict(angle="0.1", counter=0), "out_of_range"),
    (dict(angle=0.1, counter=256), "out_of_range"),
    (dict(angle=0.1, counter=-1), "out_of_range"),
    (dict(angle=0.1, counter=1.0), "out_of_range"),
    (dict(angle=0.1, counter=0, status=3), "out_of_range"),
    (dict(angle=0.1, counter=0, timestamp=math.nan), "not_finite"),
])
def test_encode_angle_rejects(proto, kwargs, reason):
    with pytest.raises(ProtocolError) as err:
        proto.encode_angle(**kwargs)
    assert err.value.reason == reason


# --- valve frame ---------------------------------------------------------------------------
@pytest.mark.parametrize("current", [0.0, 0.1, -0.1, 123.4, -1000.0, 3276.7, -3276.8])
@pytest.mark.parametrize("enable", [True, False])
def test_valve_roundtrip(proto, current, enable):
    msg = proto.encode_valve(current, counter=42, enable=enable, timestamp=3.0)
    assert msg.arbitration_id == 0x201 and msg.dlc == 8
    body = struct.pack("<hBBBBB", round(current * 10), int(enable), 42, 0, 0, 0)
    assert bytes(msg.data) == body + bytes([crc8_polydiv(body)])
    fields = proto.decode_valve(msg)
    assert isinstance(fields, ValveFrameFields)
    assert fields.current_ma == pytest.approx(current, abs=0.05)
    assert (fields.enable, fields.counter) == (enable, 42)


@pytest.mark.parametrize("current, reason", [
    (3276.8, "out_of_range"), (-3276.9, "out_of_range"), (1e6, "out_of_range"),
    (math.nan, "not_finite"), (-math.inf, "not_finite"), (None, "out_of_range"),
])
def test_encode_valve_rejects_current(proto, current, reason):
    with pytest.raises(ProtocolError) as err:
        proto.encode_valve(current, 0)
    assert err.value.reason == reason


def test_encode_valve_rejects_counter_and_enable(proto):
    with pytest.raises(ProtocolError):
        proto.encode_valve(1.0, 300)
    with pytest.raises(ProtocolError):
        proto.encode_valve(1.0, 0, enable=2)


def test_decode_valve_rejects(proto):
    good = proto.encode_valve(10.0, 1, timestamp=0.0)
    with pytest.raises(ProtocolError) as err:
        proto.decode_valve(proto.encode_angle(0.0, 1, timestamp=0.0))
    assert err.value.reason == "unknown_id"
    data = bytearray(good.data)
    data[0] ^= 0x01
    with pytest.raises(ProtocolError) as err:
        proto.decode_valve(can.Message(arbitration_id=0x201, is_extended_id=False,
                                       data=bytes(data)))
    assert err.value.reason == "bad_crc"


# --- configurability: nothing but names is hard-coded ---------------------------------------
CUSTOM_DBC = """VERSION ""
NS_ :
BS_:
BU_: S B
BO_ 2147484416 Pos: 6 S
 SG_ Crc : 7|8@0+ (1,0) [0|255] "" B
 SG_ Ctr : 15|8@0+ (1,0) [0|255] "" B
 SG_ Phi : 23|24@0- (1e-05,0) [-5|5] "rad" B
 SG_ St : 47|8@0+ (1,0) [0|3] "" B
BO_ 1024 Cmd: 4 B
 SG_ Cur : 0|16@1- (0.5,0) [-1000|1000] "mA" S
 SG_ En : 16|1@1+ (1,0) [0|1] "" S
 SG_ Ctr2 : 17|7@1+ (1,0) [0|127] "" S
 SG_ Crc2 : 24|8@1+ (1,0) [0|255] "" S
VAL_ 2147484416 St 0 "GOOD" 1 "WARMUP" 2 "BROKEN" 3 "DEAD" ;
"""


@pytest.fixture
def custom(tmp_path):
    path = tmp_path / "custom.dbc"
    path.write_text(CUSTOM_DBC)
    return SteeringProtocol(
        path, angle_frame="Pos", valve_frame="Cmd", angle_signal="Phi", status_signal="St",
        angle_counter_signal="Ctr", angle_crc_signal="Crc", current_signal="Cur",
        enable_signal="En", valve_counter_signal="Ctr2", valve_crc_signal="Crc2",
        fault_status=("BROKEN", "DEAD"),
    )


def test_custom_dbc_layout(custom):
    assert custom.angle_frame_id == 0x300 and custom.valve_frame_id == 0x400
    assert custom.angle_limits == (-5.0, 5.0)
    msg = custom.encode_angle(-4.5, 9, status=1, timestamp=0.0)
    assert msg.is_extended_id and msg.dlc == 6
    data = bytes(msg.data)
    assert data[0] == crc8_polydiv(data[1:])  # CRC in byte 0 over the other bytes
    assert data[1] == 9
    assert int.from_bytes(data[2:5], "big", signed=True) == -450000  # Motorola 24 bit
    sample = custom.decode_angle(msg)
    assert sample.angle == pytest.approx(-4.5) and sample.status == 1
    for status in (2, 3):
        with pytest.raises(ProtocolError) as err:
            custom.decode_angle(custom.encode_angle(0.0, 0, status=status, timestamp=0.0))
        assert err.value.reason == "status_fault"
    cmd = custom.encode_valve(-999.5, 100, timestamp=0.0)
    assert bytes(cmd.data)[3] == crc8_polydiv(bytes(cmd.data)[:3])
    assert custom.decode_valve(cmd) == ValveFrameFields(-999.5, True, 100)
    with pytest.raises(ProtocolError):
        custom.encode_valve(0.0, 128)  # 7-bit counter signal: DBC max 127


@pytest.mark.parametrize("kwargs", [
    dict(angle_frame="Nope"),
    dict(angle_signal="Nope"),
    dict(valve_crc_signal="Nope"),
    dict(angle_crc_signal="AngleCounter", angle_counter_signal="AngleCRC",
         status_signal="AngleStatus", fault_status=("NOPE",)),
    dict(angle_crc_signal="Angle"),  # 32-bit, not a CRC byte
    dict(status_signal="AngleCounter"),  # no value table
])
def test_bad_configuration(kwargs):
    with pytest.raises(ProtocolError) as err:
        SteeringProtocol(**kwargs)
    assert err.value.reason == "bad_dbc"


def test_missing_or_broken_dbc(tmp_path):
    with pytest.raises(ProtocolError) as err:
        SteeringProtocol(tmp_path / "missing.dbc")
    assert err.value.reason == "bad_dbc"
    broken = tmp_path / "broken.dbc"
    broken.write_text("BO_ 12 X: 8 Y\n SG_ garbage\n")
    with pytest.raises(ProtocolError) as err:
        SteeringProtocol(broken)
    assert err.value.reason == "bad_dbc"
