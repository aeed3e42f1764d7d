"""Encode and decode the steering CAN frames described by ``config/steering.dbc``.

The DBC file is the single source of truth for identifiers, DLC, byte order, bit positions,
scaling, physical limits and the status value table; this module only knows the frame and
signal *names* (configurable, with defaults matching the shipped DBC).  Two integrity rules
sit on top of the DBC layout and are documented in its ``CM_`` comments:

* CRC: the CRC signal is one byte-aligned 8-bit signal holding CRC-8/SAE-J1850
  (:func:`crc8_sae_j1850`) over all other data bytes of the frame, in frame order.
* Counter: a rolling alive counter 0..255; :func:`counter_delta` classifies a new value
  against the previous one.

No ROS imports: the bridge node wraps this module.
"""

from __future__ import annotations

import math
import numbers
import os
import time
from dataclasses import dataclass
from pathlib import Path

import can
import cantools
import cantools.database

from ..config_paths import config_candidates, config_file

__all__ = [
    "AngleSample",
    "ProtocolError",
    "SteeringProtocol",
    "ValveFrameFields",
    "counter_delta",
    "crc8_sae_j1850",
    "default_dbc_path",
]

_DBC_RELATIVE = Path("config") / "steering.dbc"


class ProtocolError(ValueError):
    """A CAN frame or a value to encode violates the steering protocol.

    Parameters
    ----------
    message : str
        Human-readable description.
    reason : str
        Machine-readable cause, one of :attr:`REASONS`.
    """

    REASONS = (
        "unknown_id",
        "bad_dlc",
        "bad_crc",
        "out_of_range",
        "decode_error",
        "not_finite",
        "status_fault",
        "bad_dbc",
    )

    def __init__(self, message: str, reason: str):
        if reason not in self.REASONS:
            raise ValueError(f"unknown ProtocolError reason {reason!r}")
        super().__init__(message)
        self.reason = reason


@dataclass(frozen=True)
class AngleSample:
    """One validated articulation-angle sample.

    Attributes
    ----------
    angle : float
        Articulation angle in rad.
    status : int
        Raw status value (see the DBC value table, e.g. 0 OK, 1 INIT).
    counter : int
        Rolling alive counter 0..255.
    timestamp : float
        Timestamp of the ``can.Message`` in s.
    """

    angle: float
    status: int
    counter: int
    timestamp: float


@dataclass(frozen=True)
class ValveFrameFields:
    """Decoded content of a valve command frame.

    Attributes
    ----------
    current_ma : float
        Commanded valve current in mA.
    enable : bool
        Amplifier output enable.
    counter : int
        Counter of the angle frame this command answers.
    """

    current_ma: float
    enable: bool
    counter: int


def _crc8_table(poly: int) -> tuple[int, ...]:
    table = []
    for byte in range(256):
        crc = byte
        for _ in range(8):
            crc = ((crc << 1) ^ poly) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
        table.append(crc)
    return tuple(table)


_CRC8_J1850_TABLE = _crc8_table(0x1D)


def crc8_sae_j1850(data: bytes) -> int:
    """Compute the CRC-8/SAE-J1850 of `data`.

    Parameters: width 8, polynomial 0x1D, init 0xFF, no reflection, xorout 0xFF
    (check value 0x4B for ``b"123456789"``).

    Parameters
    ----------
    data : bytes-like
        Bytes to protect.

    Returns
    -------
    int
        CRC in 0..255.
    """
    if isinstance(data, str) or not isinstance(data, (bytes, bytearray, memoryview)):
        raise TypeError(f"crc8_sae_j1850 expects bytes, got {type(data).__name__}")
    crc = 0xFF
    for byte in bytes(data):
        crc = _CRC8_J1850_TABLE[crc ^ byte]
    return crc ^ 0xFF


def _check_counter(value, name: str = "counter") -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ProtocolError(f"{name} must be an integer 0..255, got {value!r}", "out_of_range")
    if not 0 <= int(value) <= 255:
        raise ProtocolError(f"{name} must be in 0..255, got {value}", "out_of_range")
    return int(value)


def counter_delta(prev: int, new: int) -> int:
    """Return the forward distance from `prev` to `new` of a rolling uint8 counter.

    .. math:: \\Delta = (c_{new} - c_{prev}) \\bmod 256

    Interpretation used by the bridge: 0 duplicate frame, 1 next frame in order,
    2..128 in order with :math:`\\Delta - 1` frames missed, above 128 out of order (an older
    frame arriving late, or a sender reset): discard it.

    Parameters
    ----------
    prev, new : int
        Counter values in 0..255.

    Returns
    -------
    int
        Delta in 0..255.
    """
    return (_check_counter(new, "new") - _check_counter(prev, "prev")) % 256


def default_dbc_path() -> Path:
    """Locate ``config/steering.dbc`` of an installed package or of the source checkout.

    The installed share directory (via ``ament_index_python``) is tried first, then the source
    tree relative to this file.

    Returns
    -------
    pathlib.Path
        Existing DBC file.

    Raises
    ------
    ProtocolError
        If neither location holds the file (reason ``"bad_dbc"``).
    """
    path = config_file(_DBC_RELATIVE.name)
    if path is not None:
        return path
    raise ProtocolError(
        "steering DBC not found; looked in "
        + ", ".join(str(p) for p in config_candidates(_DBC_RELATIVE.name)),
        "bad_dbc",
    )


@dataclass(frozen=True)
class _Frame:
    message: cantools.database.Message
    crc_signal: str
    crc_byte: int


class SteeringProtocol:
    """Encode and validate the articulation-angle and valve-command frames.

    Parameters
    ----------
    dbc_path : str or path-like, optional
        DBC file; default :func:`default_dbc_path`.
    angle_frame, valve_frame : str
        Frame names in the DBC.
    angle_signal, status_signal, angle_counter_signal, angle_crc_signal : str
        Signal names of the angle frame.
    current_signal, enable_signal, valve_counter_signal, valve_crc_signal : str
        Signal names of the valve frame.
    fault_status : tuple of str
        Names (from the DBC value table of `status_signal`) that make
        :meth:`decode_angle` raise ``status_fault``.
    check_crc : bool
        Verify the CRC byte in the decoders (encoders always compute it).

    Raises
    ------
    ProtocolError
        Reason ``"bad_dbc"`` if the file is missing or unparsable, or a named frame or signal
        is absent or unsuitable (CRC not a byte-aligned 8-bit signal, no status value table).
    """

    def __init__(
        self,
        dbc_path: str | os.PathLike | None = None,
        *,
        angle_frame: str = "ArticulationAngle",
        valve_frame: str = "ValveCommand",
        angle_signal: str = "Angle",
        status_signal: str = "AngleStatus",
        angle_counter_signal: str = "AngleCounter",
        angle_crc_signal: str = "AngleCRC",
        current_signal: str = "ValveCurrent",
        enable_signal: str = "ValveEnable",
        valve_counter_signal: str = "ValveCounter",
        valve_crc_signal: str = "ValveCRC",
        fault_status: tuple[str, ...] = ("FAULT",),
        check_crc: bool = True,
    ):
        path = Path(dbc_path) if dbc_path is not None else default_dbc_path()
        if not path.is_file():
            raise ProtocolError(f"DBC file {str(path)!r} does not exist", "bad_dbc")
        try:
            self._db = cantools.database.load_file(str(path), database_format="dbc", strict=True)
        except (cantools.database.UnsupportedDatabaseFormatError, cantools.database.Error,
                OSError, UnicodeDecodeError, ValueError) as exc:
            raise ProtocolError(f"cannot parse DBC file {str(path)!r}: {exc}", "bad_dbc") from exc
        self.dbc_path = path
        self.check_crc = bool(check_crc)

        self._angle = self._frame(angle_frame, angle_crc_signal)
        self._valve = self._frame(valve_frame, valve_crc_signal)
        self._sig = {
            "angle": self._signal(self._angle, angle_signal),
            "status": self._signal(self._angle, status_signal),
            "angle_counter": self._signal(self._angle, angle_counter_signal),
            "current": self._signal(self._valve, current_signal),
            "enable": self._signal(self._valve, enable_signal),
            "valve_counter": self._signal(self._valve, valve_counter_signal),
        }
        choices = self._sig["status"].choices
        if not choices:
            raise ProtocolError(
                f"status signal {status_signal!r} has no value table (VAL_) in the DBC", "bad_dbc"
            )
        self._status_choices = {int(k): str(v) for k, v in choices.items()}
        unknown = set(fault_status) - set(self._status_choices.values())
        if unknown:
            raise ProtocolError(
                f"fault status names {sorted(unknown)} not in the DBC value table "
                f"{self._status_choices}",
                "bad_dbc",
            )
        self._fault_values = frozenset(
            k for k, v in self._status_choices.items() if v in set(fault_status)
        )

    # -- DBC lookup -----------------------------------------------------------------------
    def _frame(self, name: str, crc_signal: str) -> _Frame:
        try:
            message = self._db.get_message_by_name(name)
        except KeyError:
            raise ProtocolError(f"frame {name!r} not in DBC {str(self.dbc_path)!r}",
                                "bad_dbc") from None
        try:
            crc = message.get_signal_by_name(crc_signal)
        except KeyError:
            raise ProtocolError(f"CRC signal {crc_signal!r} not in frame {name!r}",
                                "bad_dbc") from None
        if crc.length != 8 or crc.is_signed or crc.is_float or crc.scale != 1 or crc.offset != 0:
            raise ProtocolError(f"CRC signal {crc_signal!r} must be an unscaled uint8",
                                "bad_dbc")
        # Intel start bit is the LSB, Motorola start bit the MSB (bit 7 of its byte).
        aligned = crc.start % 8 == (0 if crc.byte_order == "little_endian" else 7)
        if not aligned:
            raise ProtocolError(f"CRC signal {crc_signal!r} must occupy exactly one byte",
                                "bad_dbc")
        return _Frame(message=message, crc_signal=crc_signal, crc_byte=crc.start // 8)

    @staticmethod
    def _signal(frame: _Frame, name: str):
        try:
            return frame.message.get_signal_by_name(name)
        except KeyError:
            raise ProtocolError(f"signal {name!r} not in frame {frame.message.name!r}",
                                "bad_dbc") from None

    @staticmethod
    def _limits(signal) -> tuple[float, float]:
        lo = signal.minimum
        hi = signal.maximum
        if lo is None or hi is None:
            raise ProtocolError(f"signal {signal.name!r} has no [min|max] in the DBC", "bad_dbc")
        return float(lo), float(hi)

    # -- properties -----------------------------------------------------------------------
    @property
    def angle_frame_id(self) -> int:
        """Arbitration id of the angle frame."""
        return self._angle.message.frame_id

    @property
    def valve_frame_id(self) -> int:
        """Arbitration id of the valve command frame."""
        return self._valve.message.frame_id

    @property
    def angle_limits(self) -> tuple[float, float]:
        """Physical (min, max) of the angle signal in rad."""
        return self._limits(self._sig["angle"])

    @property
    def valve_current_limits(self) -> tuple[float, float]:
        """Physical (min, max) of the valve current signal in mA."""
        return self._limits(self._sig["current"])

    @property
    def angle_resolution(self) -> float:
        """Angle quantisation step in rad (DBC scale)."""
        return abs(float(self._sig["angle"].scale))

    @property
    def current_resolution(self) -> float:
        """Valve current quantisation step in mA (DBC scale)."""
        return abs(float(self._sig["current"].scale))

    @property
    def angle_cycle_time(self) -> float | None:
        """Nominal angle frame period in s (DBC ``GenMsgCycleTime``), or None."""
        ms = self._angle.message.cycle_time
        return None if ms is None or ms <= 0 else ms / 1000.0

    @property
    def status_choices(self) -> dict[int, str]:
        """Raw status value -> name, from the DBC value table."""
        return dict(self._status_choices)

    # -- helpers --------------------------------------------------------------------------
    @staticmethod
    def _crc_of(frame: _Frame, data: bytes) -> int:
        return crc8_sae_j1850(data[: frame.crc_byte] + data[frame.crc_byte + 1:])

    def _encode(self, frame: _Frame, values: dict, timestamp: float) -> can.Message:
        values = dict(values)
        values[frame.crc_signal] = 0
        try:
            data = bytearray(frame.message.encode(values, scaling=True, strict=True))
        except (cantools.database.EncodeError, ValueError, KeyError, OverflowError) as exc:
            raise ProtocolError(f"cannot encode {frame.message.name}: {exc}",
                                "out_of_range") from exc
        data[frame.crc_byte] = self._crc_of(frame, bytes(data))
        return can.Message(
            arbitration_id=frame.message.frame_id,
            is_extended_id=frame.message.is_extended_frame,
            data=bytes(data),
            dlc=len(data),
            timestamp=timestamp,
        )

    def _decode(self, frame: _Frame, msg: can.Message) -> dict:
        name = frame.message.name
        if not isinstance(msg, can.Message):
            raise ProtocolError(f"expected can.Message, got {type(msg).__name__}", "decode_error")
        if (msg.arbitration_id != frame.message.frame_id
                or bool(msg.is_extended_id) != bool(frame.message.is_extended_frame)):
            raise ProtocolError(
                f"frame id 0x{msg.arbitration_id:X} (extended={msg.is_extended_id}) is not "
                f"{name} (0x{frame.message.frame_id:X})",
                "unknown_id",
            )
        if msg.is_error_frame or msg.is_remote_frame:
            raise ProtocolError(f"{name}: error or remote frame carries no data", "decode_error")
        data = bytes(msg.data)
        if msg.dlc != frame.message.length or len(data) != frame.message.length:
            raise ProtocolError(
                f"{name}: DLC {msg.dlc} with {len(data)} data bytes, expected "
                f"{frame.message.length}",
                "bad_dlc",
            )
        if self.check_crc:
            expected = self._crc_of(frame, data)
            if data[frame.crc_byte] != expected:
                raise ProtocolError(
                    f"{name}: CRC 0x{data[frame.crc_byte]:02X} != computed 0x{expected:02X}",
                    "bad_crc",
                )
        try:
            return frame.message.decode(data, decode_choices=False, scaling=True)
        except (cantools.database.DecodeError, ValueError, KeyError) as exc:
            raise ProtocolError(f"{name}: {exc}", "decode_error") from exc

    def _check_physical(self, signal, value: float, *, decoded: bool) -> float:
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            raise ProtocolError(f"{signal.name} must be a real number, got {value!r}",
                                "out_of_range")
        value = float(value)
        if not math.isfinite(value):
            raise ProtocolError(f"{signal.name} is not finite: {value}", "not_finite")
        lo, hi = self._limits(signal)
        # Decoded values are raw * scale: allow half a step of float rounding at the limits.
        tol = 0.5 * abs(float(signal.scale)) if decoded else 0.0
        if not lo - tol <= value <= hi + tol:
            raise ProtocolError(
                f"{signal.name} = {value} outside the DBC range [{lo}, {hi}]"
                + (f" {signal.unit}" if signal.unit else ""),
                "out_of_range",
            )
        return value

    # -- angle frame ----------------------------------------------------------------------
    def decode_angle(self, msg: can.Message) -> AngleSample:
        """Validate and decode an articulation-angle frame.

        Checks, in order: identifier, DLC, CRC (if `check_crc`), status value (must be in the
        DBC value table; fault values raise), finiteness and DBC range of the angle.  A status
        such as INIT is returned, not rejected: the caller decides whether to use the angle.

        Parameters
        ----------
        msg : can.Message
            Received frame.

        Returns
        -------
        AngleSample

        Raises
        ------
        ProtocolError
            With ``reason`` naming the failed check.
        """
        values = self._decode(self._angle, msg)
        status = values[self._sig["status"].name]
        if status not in self._status_choices:
            raise ProtocolError(
                f"status {status} not in the DBC value table {self._status_choices}",
                "out_of_range",
            )
        if status in self._fault_values:
            raise ProtocolError(f"sensor reports {self._status_choices[status]}",
                                "status_fault")
        angle = self._check_physical(self._sig["angle"], values[self._sig["angle"].name],
                                     decoded=True)
        counter = int(values[self._sig["angle_counter"].name])
        return AngleSample(angle=angle, status=int(status), counter=counter,
                           timestamp=float(msg.timestamp))

    def encode_angle(self, angle: float, counter: int, status: int = 0,
                     timestamp: float | None = None) -> can.Message:
        """Build an articulation-angle frame (simulated sensor, tests).

        Parameters
        ----------
        angle : float
            Angle in rad, within :attr:`angle_limits`.
        counter : int
            Alive counter 0..255.
        status : int
            Raw status value from the DBC value table.
        timestamp : float, optional
            ``can.Message`` timestamp in s; default ``time.time()``.

        Returns
        -------
        can.Message

        Raises
        ------
        ProtocolError
            ``not_finite`` or ``out_of_range`` for bad arguments.
        """
        angle = self._check_physical(self._sig["angle"], angle, decoded=False)
        counter = _check_counter(counter)
        if isinstance(status, bool) or not isinstance(status, numbers.Integral) \
                or int(status) not in self._status_choices:
            raise ProtocolError(
                f"status {status!r} not in the DBC value table {self._status_choices}",
                "out_of_range",
            )
        ts = time.time() if timestamp is None else self._timestamp(timestamp)
        return self._encode(self._angle, {
            self._sig["angle"].name: angle,
            self._sig["status"].name: int(status),
            self._sig["angle_counter"].name: counter,
        }, ts)

    # -- valve frame ----------------------------------------------------------------------
    def encode_valve(self, current_ma: float, counter: int, enable: bool = True,
                     timestamp: float | None = None) -> can.Message:
        """Build a valve command frame.

        Out-of-range currents are rejected, not clipped: saturation is the controller's job.

        Parameters
        ----------
        current_ma : float
            Valve current in mA, within :attr:`valve_current_limits`.
        counter : int
            Counter of the angle frame this command answers (0..255).
        enable : bool
            Amplifier output enable.
        timestamp : float, optional
            ``can.Message`` timestamp in s; default ``time.time()``.

        Returns
        -------
        can.Message

        Raises
        ------
        ProtocolError
            ``not_finite`` or ``out_of_range`` for bad arguments.
        """
        current = self._check_physical(self._sig["current"], current_ma, decoded=False)
        counter = _check_counter(counter)
        if not isinstance(enable, (bool, numbers.Integral)) or int(enable) not in (0, 1):
            raise ProtocolError(f"enable must be a bool, got {enable!r}", "out_of_range")
        ts = time.time() if timestamp is None else self._timestamp(timestamp)
        return self._encode(self._valve, {
            self._sig["current"].name: current,
            self._sig["enable"].name: int(bool(enable)),
            self._sig["valve_counter"].name: counter,
        }, ts)

    def decode_valve(self, msg: can.Message) -> ValveFrameFields:
        """Validate and decode a valve command frame (simulated amplifier, tests).

        Parameters
        ----------
        msg : can.Message
            Received frame.

        Returns
        -------
        ValveFrameFields

        Raises
        ------
        ProtocolError
            With ``reason`` naming the failed check.
        """
        values = self._decode(self._valve, msg)
        current = self._check_physical(self._sig["current"], values[self._sig["current"].name],
                                       decoded=True)
        return ValveFrameFields(
            current_ma=current,
            enable=bool(values[self._sig["enable"].name]),
            counter=int(values[self._sig["valve_counter"].name]),
        )

    @staticmethod
    def _timestamp(value) -> float:
        if isinstance(value, bool) or not isinstance(value, numbers.Real) \
                or not math.isfinite(float(value)):
            raise ProtocolError(f"timestamp must be a finite number, got {value!r}",
                                "not_finite")
        return float(value)
