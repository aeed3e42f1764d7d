"""The safety supervisor at the valve: which current the valve may get, frame by frame.

The CAN bridge is the last node before the wire; it asks this supervisor about every angle frame
it decodes and every command it receives, and sends what the supervisor allows. No ROS imports:
a command's *source* is any hashable identity (the bridge uses the DDS publisher GID, which a
participant cannot choose for another's writer), a time is seconds in the bridge's time base.

Decisions, each counted under its own name (:attr:`ValveSupervisor.counts`):

Sensor trust (angle frames, after the DBC checks of `SteeringProtocol.decode_angle`):

- counter +1: in order, used. +2..+``1 + MAX_LOST_FRAMES``: in order after lost frames (``missed``).
- counter +0 with the same payload: a repeated frame (``duplicate``), dropped.
- counter +0 with another payload (``counter_conflict``), a jump beyond the lost-frame allowance
  (``counter_jump``) or a step back (``counter_backward``): two senders on the angle ID, or a
  sender reset. A fault, never a resync.
- a status other than OK (``status_<NAME>``, e.g. ``status_INIT``): a fault; the angle is unused.
- a frame on the valve ID that the bridge did not send (``foreign_valve_frame``): someone else
  drives the valve; a fault.
- the sensor period, the mean frame interval over the last ``PERIOD_WINDOW`` frames (lost frames
  counted by the counter) once ``PERIOD_MIN_FRAMES`` are in, outside ``PERIOD_TOLERANCE`` of the
  DBC cycle time
  (``period_fault``): the controller's sample time would be wrong; a fault. Until
  ``PERIOD_MIN_FRAMES`` intervals are measured the period is unverified and only zero current
  goes out.

A fault zeroes the valve at once, withdraws the arm (see below) and withholds every angle until
``TRUST_AFTER`` consecutive in-order OK frames (at the DBC period, with no foreign valve frame)
restore trust.

Commands (the arming handshake names the commander):

- ``claim(source, name)`` arms `source`: granted when nobody holds the arm, when `source` holds
  it, or when the holder is silent (no command for ``cmd_timeout``); otherwise refused
  (``rejected_claim``). ``release(source)`` disarms the holder.
- a command from any other source is ignored (``rejected_foreign_command``): no frame at all.
- the holder's command must answer an angle sample the bridge published: a stamp later than
  the newest one (``rejected_future_stamp``; the arm is withdrawn, the commander's clock is not
  the sensor's), a stamp of no recent sample (``rejected_unknown_stamp``) or one older than
  ``cmd_timeout`` (``rejected_stale_command``) gets zero current.
- no trusted angle, an unverified period or an active fault: zero (``blocked_untrusted``).
- the newest sample older than ``sensor_timeout`` when the command is decided (the sensor fell
  silent and the command is late for its last sample): zero (``blocked_silent_sensor``).
- the articulation window: within ``margin`` of a mechanical end, a current that drives further
  toward it is zeroed (``window_blocked``), whoever commands it; toward the centre passes.
"""

from __future__ import annotations

import collections
import math
from dataclasses import dataclass

__all__ = [
    "ARM_EVENTS",
    "CommandDecision",
    "FUTURE_TOLERANCE",
    "MAX_LOST_FRAMES",
    "PERIOD_MIN_FRAMES",
    "PERIOD_TOLERANCE",
    "PERIOD_WINDOW",
    "STAMP_MEMORY",
    "TRUST_AFTER",
    "ValveSupervisor",
    "Window",
]

MAX_LOST_FRAMES = 2        # counter gaps up to this many lost frames are losses, not a fault
TRUST_AFTER = 50           # consecutive good frames (0.5 s at 100 Hz) that end a sensor fault
PERIOD_WINDOW = 100        # frames over which the sensor period is averaged
# Intervals measured before the period counts as verified: over 40 periods a stamp made late by
# a 75 ms scheduling pause (receive-time stamps on a busy computer) moves the mean by less than
# the tolerance; a sensor at half or twice the DBC rate is off by 50-100 %.
PERIOD_MIN_FRAMES = 40
PERIOD_TOLERANCE = 0.25    # relative deviation of the mean period from the DBC cycle time
STAMP_MEMORY = 64          # recent published samples a command may answer
FUTURE_TOLERANCE = 1e-6    # s: a command stamp later than the newest sample by more is rejected

ARM_EVENTS = ("granted", "refused", "released", "revoked")


@dataclass(frozen=True)
class Window:
    """The articulation window: mechanical range [lower, upper] less `margin` at each end [rad]."""

    lower: float
    upper: float
    margin: float

    def __post_init__(self):
        values = (self.lower, self.upper, self.margin)
        if not all(math.isfinite(v) for v in values):
            raise ValueError(f"articulation window {values} must be finite")
        if self.margin < 0.0 or self.lower + self.margin >= self.upper - self.margin:
            raise ValueError(f"articulation window [{self.lower}, {self.upper}] with margin "
                             f"{self.margin} leaves no room to steer")

    @property
    def inner(self) -> tuple[float, float]:
        """The range in which any current is allowed [rad]."""
        return self.lower + self.margin, self.upper - self.margin

    def allows(self, angle: float, u: float) -> bool:
        """True unless `u` drives `angle` further toward an end it is within `margin` of.

        Positive current increases the angle (the DBC's sign convention).
        """
        lo, hi = self.inner
        return not ((angle >= hi and u > 0.0) or (angle <= lo and u < 0.0))


@dataclass(frozen=True)
class CommandDecision:
    """What the bridge does with one command.

    Attributes
    ----------
    send : bool
        False: ignore the command (no frame).
    u : float
        Normalised current to send (0 when blocked).
    counter : int or None
        Alive counter of the sample answered (None: the newest one).
    event : str
        Counter name of the decision ('' for a command passed unchanged).
    """

    send: bool
    u: float = 0.0
    counter: int | None = None
    event: str = ""


class ValveSupervisor:
    """Sensor trust, the arm and the window, decided in one place (not thread-safe: lock it).

    Parameters
    ----------
    cycle_time : float
        Nominal sensor period from the DBC [s].
    window : Window
        The articulation window.
    cmd_timeout : float
        A holder command older than this (against the newest sample) is stale [s].
    sensor_timeout : float
        A newest sample older than this when a command is decided: the sensor is silent [s].
    status_names : dict
        Raw sensor status -> name (DBC value table); only 'OK' is usable.
    """

    def __init__(self, cycle_time: float, window: Window, cmd_timeout: float,
                 sensor_timeout: float, status_names: dict):
        if not (math.isfinite(cycle_time) and cycle_time > 0.0):
            raise ValueError(f"sensor cycle time must be positive, got {cycle_time}")
        self.cycle_time = float(cycle_time)
        self.window = window
        self.cmd_timeout = float(cmd_timeout)
        self.sensor_timeout = float(sensor_timeout)
        self._status_names = dict(status_names)
        self.counts = collections.Counter()
        self.holder = None             # (source, name) of the armed commander
        self._holder_since = None      # sample time of the grant
        self._last_command = None      # stamp [s] of the holder's newest accepted command
        self._last = None              # (counter, payload, t, angle) of the newest frame used
        self._samples = collections.OrderedDict()   # stamp ns -> counter of published samples
        self._intervals = collections.deque(maxlen=PERIOD_WINDOW)  # (dt, counter steps)
        self.fault = "no angle frame yet"             # '' while the sensor is trusted
        self._faulted = False          # a fault (not just start-up) is active
        self._good_run = 0
        self.events = []               # (event, commander, reason) for the bridge to announce

    # ------------------------------------------------------------------------- sensor trust
    @property
    def trusted(self) -> bool:
        """True when the newest angle may be used and a non-zero current may go out."""
        return not self.fault

    @property
    def faulted(self) -> bool:
        """True while a sensor fault (not just the start-up verification) withholds the angle."""
        return self._faulted

    @property
    def newest(self):
        """(t, angle) of the newest trusted sample, or None."""
        return None if self._last is None else (self._last[2], self._last[3])

    def period(self) -> float | None:
        """Mean sensor period over the last frames [s], or None before PERIOD_MIN_FRAMES."""
        if len(self._intervals) < PERIOD_MIN_FRAMES:
            return None
        span = sum(dt for dt, _ in self._intervals)
        steps = sum(n for _, n in self._intervals)
        return span / steps

    def _set_fault(self, event: str, reason: str) -> None:
        self.counts[event] += 1
        self.fault = reason
        self._faulted = True
        self._good_run = 0
        self._intervals.clear()
        self._revoke(reason)

    def on_angle(self, counter: int, payload: bytes, status: int, t: float, angle: float):
        """Judge one decoded angle frame; return the rate [rad/s] to publish, or None.

        The rate is the angle change over the counter's elapsed sensor periods, so frames that
        arrive in bursts do not fake high rates.
        """
        name = self._status_names.get(status, str(status))
        if name != "OK":
            self._set_fault(f"status_{name}", f"sensor status {name}")
            return None
        last = self._last
        steps = 1
        if last is not None:
            delta = (counter - last[0]) % 256
            if delta == 0:
                if payload == last[1]:
                    self.counts["duplicate"] += 1
                    return None
                self._set_fault("counter_conflict", f"two frames with counter {counter} and "
                                "different data: a second sender on the angle ID")
                return None
            if delta > 128:
                self._set_fault("counter_backward", f"counter stepped back from {last[0]} to "
                                f"{counter}: a second sender or a sensor reset")
                self._last = (counter, payload, t, angle)
                return None
            if delta > 1 + MAX_LOST_FRAMES:
                self._set_fault("counter_jump", f"counter jumped by {delta} ({last[0]} -> "
                                f"{counter}): a second sender or a replayed frame")
                self._last = (counter, payload, t, angle)
                return None
            if delta > 1:
                self.counts["missed"] += delta - 1
            steps = delta
            if t > last[2]:
                self._intervals.append((t - last[2], steps))
        rate = 0.0 if last is None else (angle - last[3]) / (steps * self.cycle_time)
        self._last = (counter, payload, t, angle)
        self._good_run += 1
        period = self.period()
        if period is not None and abs(period / self.cycle_time - 1.0) > PERIOD_TOLERANCE:
            self._set_fault("period_fault", f"sensor period {period * 1e3:.1f} ms, the DBC "
                            f"cycle is {self.cycle_time * 1e3:.1f} ms")
            return None
        if self._faulted:
            if self._good_run < TRUST_AFTER or period is None:
                return None
            self._faulted = False
            self.counts["trust_restored"] += 1
        self.fault = "" if period is not None else "sensor period not verified yet"
        self._samples[int(round(t * 1e9))] = counter
        while len(self._samples) > STAMP_MEMORY:
            self._samples.popitem(last=False)
        return rate

    def on_foreign_valve_frame(self) -> None:
        """A frame on the valve ID that the bridge did not send."""
        self._set_fault("foreign_valve_frame", "a third party sends on the valve ID")

    def forget_sensor(self, reason: str) -> None:
        """Start over (the bus was re-opened): the sensor must prove itself again."""
        self._last = None
        self._intervals.clear()
        self._samples.clear()
        self.fault = reason
        self._faulted = False
        self._good_run = 0
        self._revoke(reason)

    # -------------------------------------------------------------------------------- arm
    def _holder_silent(self) -> bool:
        newest = self.newest
        if newest is None:
            return True
        since = self._last_command if self._last_command is not None else self._holder_since
        return since is None or newest[0] - since > self.cmd_timeout

    def _announce(self, event: str, commander: str, reason: str) -> None:
        self.events.append((event, commander, reason))

    def _revoke(self, reason: str) -> None:
        if self.holder is not None:
            name = self.holder[1]
            self.holder = None
            self.counts["arm_revoked"] += 1
            self._announce("revoked", name, reason)

    def claim(self, source, name: str) -> bool:
        """Arm `source` (called `name`) if the arm is free or its holder silent.

        A source without identity (empty) is never armed.
        """
        if not source:
            self.counts["rejected_claim"] += 1
            self._announce("refused", name, "the claim's writer has no identity")
            return False
        if self.holder is not None and self.holder[0] != source and not self._holder_silent():
            self.counts["rejected_claim"] += 1
            self._announce("refused", name, f"the valve is armed for {self.holder[1]}")
            return False
        if self.holder is not None and self.holder[0] != source:
            self.counts["arm_taken_over"] += 1
        if self.holder is None or self.holder[0] != source:
            self._last_command = None
            newest = self.newest
            self._holder_since = None if newest is None else newest[0]
        self.holder = (source, name)
        self.counts["arm_granted"] += 1
        self._announce("granted", name, "")
        return True

    def release(self, source) -> bool:
        """Disarm `source` if it holds the arm."""
        if self.holder is None or self.holder[0] != source:
            self.counts["rejected_release"] += 1
            return False
        name = self.holder[1]
        self.holder = None
        self.counts["arm_released"] += 1
        self._announce("released", name, "")
        return True

    @property
    def last_command(self) -> float | None:
        """Stamp of the holder's newest accepted command [s], or None."""
        return self._last_command

    def command(self, source, stamp_ns: int, u: float, now: float) -> CommandDecision:
        """Decide one command: from whom, answering which sample, and what may pass.

        `now` is the time of the decision in the sensor's time base [s].
        """
        if self.holder is None or self.holder[0] != source:
            self.counts["rejected_foreign_command"] += 1
            return CommandDecision(send=False)
        counter = self._samples.get(stamp_ns)
        newest = self.newest
        stamp = stamp_ns * 1e-9
        if newest is not None and stamp > newest[0] + FUTURE_TOLERANCE:
            self._revoke(f"command stamped {stamp - newest[0]:.3f} s after the newest angle "
                         "sample")
            return self._zero("rejected_future_stamp")
        if not math.isfinite(u):
            return self._zero("rejected_command_nan", counter)
        if u != 0.0:
            if counter is None:
                return self._zero("rejected_unknown_stamp")
            if newest[0] - stamp > self.cmd_timeout:
                return self._zero("rejected_stale_command", counter)
        self._last_command = stamp if counter is not None else self._last_command
        if u != 0.0 and not self.trusted:
            return self._zero("blocked_untrusted", counter)
        if u != 0.0 and now - newest[0] > self.sensor_timeout:
            return self._zero("blocked_silent_sensor", counter)
        if abs(u) > 1.0:
            self.counts["clipped_command"] += 1
            u = max(-1.0, min(1.0, u))
        if newest is not None and not self.window.allows(newest[1], u):
            return self._zero("window_blocked", counter)
        return CommandDecision(send=True, u=u, counter=counter)

    def _zero(self, event: str, counter=None) -> CommandDecision:
        self.counts[event] += 1
        return CommandDecision(send=True, u=0.0, counter=counter, event=event)
