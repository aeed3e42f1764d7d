"""ValveSupervisor without ROS: sensor trust, the arm, stamps and the window, case by case."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from steertune_ros.canbus.supervisor import (MAX_LOST_FRAMES, PERIOD_MIN_FRAMES,
                                             PERIOD_TOLERANCE, TRUST_AFTER, ValveSupervisor,
                                             Window)

CYCLE = 0.01
SENSOR_TIMEOUT = 0.1
STATUS = {0: "OK", 1: "INIT", 2: "FAULT"}
WINDOW = Window(-0.7, 0.7, 0.1)
HOLDER, OTHER = b"holder", b"other"


class Sensor:
    """Feeds a supervisor frames at the DBC period; returns what it decided."""

    def __init__(self, sup, t0=100.0):
        self.sup, self.t, self.counter = sup, t0, 0

    def frame(self, angle=0.0, status=0, counter=None, dt=CYCLE, payload=None):
        self.t += dt
        c = self.counter if counter is None else counter
        if counter is None:
            self.counter = (self.counter + 1) % 256
        data = payload if payload is not None else f"{c}:{angle}".encode()
        return self.sup.on_angle(c % 256, data, status, self.t, angle)

    def stamp_ns(self):
        return int(round(self.t * 1e9))

    def command(self, source, u, stamp_ns=None, late=0.0):
        """Decide `u` from `source` answering the newest frame, `late` after it [s]."""
        stamp_ns = self.stamp_ns() if stamp_ns is None else stamp_ns
        return self.sup.command(source, stamp_ns, u, self.t + late)


def _trusted(cmd_timeout=0.1):
    sup = ValveSupervisor(CYCLE, WINDOW, cmd_timeout, SENSOR_TIMEOUT, STATUS)
    sensor = Sensor(sup)
    for _ in range(PERIOD_MIN_FRAMES + 1):
        sensor.frame()
    assert sup.trusted
    return sup, sensor


def test_window_allows_only_currents_toward_the_centre_near_an_end():
    lo, hi = WINDOW.inner
    assert (lo, hi) == pytest.approx((-0.6, 0.6))
    assert WINDOW.allows(0.0, 1.0) and WINDOW.allows(0.0, -1.0)
    assert not WINDOW.allows(0.6, 0.1) and WINDOW.allows(0.6, -0.1) and WINDOW.allows(0.6, 0.0)
    assert not WINDOW.allows(-0.65, -0.1) and WINDOW.allows(-0.65, 0.1)
    with pytest.raises(ValueError):
        Window(-0.1, 0.1, 0.1)
    with pytest.raises(ValueError):
        Window(-0.7, math.nan, 0.1)


def test_the_period_must_be_verified_before_any_current():
    sup = ValveSupervisor(CYCLE, WINDOW, 0.1, SENSOR_TIMEOUT, STATUS)
    sensor = Sensor(sup)
    sup.claim(HOLDER, "/controller")
    for k in range(PERIOD_MIN_FRAMES + 1):
        assert sensor.frame() is not None              # published during the check
        assert sup.trusted is (k == PERIOD_MIN_FRAMES)
        decision = sensor.command(HOLDER, 0.5)
        assert decision.u == (0.5 if k == PERIOD_MIN_FRAMES else 0.0)
    assert sup.period() == pytest.approx(CYCLE)


def test_rate_is_the_change_over_the_counters_periods_not_the_arrival_gap():
    sup, sensor = _trusted()
    assert sensor.frame(0.0) == 0.0
    assert sensor.frame(0.001, dt=1e-4) == pytest.approx(0.1)        # burst: still 0.1 rad/s
    sensor.counter += 1                                                # one frame lost
    assert sensor.frame(0.003, dt=0.02) == pytest.approx(0.002 / (2 * CYCLE))
    assert sup.counts["missed"] == 1


@pytest.mark.parametrize("period,faults", [(0.02, True), (0.005, True),
                                           (CYCLE * (1 + 0.8 * PERIOD_TOLERANCE), False),
                                           (CYCLE * (1 - 0.8 * PERIOD_TOLERANCE), False)])
def test_sensor_period_is_checked_against_the_dbc_cycle(period, faults):
    sup = ValveSupervisor(CYCLE, WINDOW, 0.1, SENSOR_TIMEOUT, STATUS)
    sensor = Sensor(sup)
    for _ in range(PERIOD_MIN_FRAMES + 1):
        sensor.frame(dt=period)
    assert (sup.counts["period_fault"] >= 1) is faults
    assert sup.trusted is not faults


@pytest.mark.parametrize("case,counter", [
    ("conflict", "counter_conflict"), ("jump", "counter_jump"),
    ("backward", "counter_backward"), ("init", "status_INIT")])
def test_sensor_faults_zero_revoke_and_need_trust_after_good_frames(case, counter):
    sup, sensor = _trusted()
    sup.claim(HOLDER, "/controller")
    last = sensor.counter - 1
    if case == "conflict":
        assert sensor.frame(0.3, counter=last) is None
    elif case == "jump":
        assert sensor.frame(counter=last + 2 + MAX_LOST_FRAMES) is None
    elif case == "backward":
        assert sensor.frame(counter=last - 3) is None
    else:
        assert sensor.frame(status=1) is None
    assert sup.counts[counter] == 1
    assert sup.holder is None and not sup.trusted and sup.faulted
    assert sup.events[-1][0] == "revoked"
    if case in ("jump", "backward"):         # the sequence continues from the new counter
        sensor.counter = (sup._last[0] + 1) % 256
    for k in range(TRUST_AFTER):
        assert (sensor.frame() is None) is (k < TRUST_AFTER - 1)
    assert sup.trusted and sup.counts["trust_restored"] == 1
    assert sensor.command(HOLDER, 0.5).send is False   # the arm is gone


def test_a_repeated_frame_is_a_duplicate_not_a_fault():
    sup, sensor = _trusted()
    sensor.counter -= 1
    payload = f"{sensor.counter}:0.0".encode()
    assert sensor.frame(payload=payload) is None
    assert sup.counts["duplicate"] == 1 and sup.trusted


def test_the_arm_belongs_to_one_writer():
    sup, sensor = _trusted(cmd_timeout=0.1)
    assert sup.claim(HOLDER, "/controller")
    assert sensor.command(OTHER, 0.5).send is False
    assert sup.counts["rejected_foreign_command"] == 1
    assert sensor.command(HOLDER, 0.5).u == 0.5
    assert not sup.claim(OTHER, "/intruder") and sup.counts["rejected_claim"] == 1
    assert not sup.release(OTHER) and sup.holder[0] == HOLDER
    for _ in range(11):                             # the holder falls silent for > cmd_timeout
        sensor.frame()
    assert sup.claim(OTHER, "/next") and sup.counts["arm_taken_over"] == 1
    assert sup.release(OTHER) and sup.holder is None


def test_stamps_must_name_a_recent_published_sample():
    sup, sensor = _trusted(cmd_timeout=0.05)
    sup.claim(HOLDER, "/controller")
    now = sensor.stamp_ns()
    assert sensor.command(HOLDER, 0.5, stamp_ns=now - 3_000_000).event == \
        "rejected_unknown_stamp"
    old = now
    for _ in range(6):
        sensor.frame()
    assert sensor.command(HOLDER, 0.5, stamp_ns=old).event == "rejected_stale_command"
    assert sensor.command(HOLDER, math.nan).event == "rejected_command_nan"
    assert sensor.command(HOLDER, 0.5, stamp_ns=sensor.stamp_ns() + 10**15).event == \
        "rejected_future_stamp"
    assert sup.holder is None                        # a future stamp withdraws the arm


def test_a_command_decided_after_the_sensor_fell_silent_is_zero():
    sup, sensor = _trusted()
    sup.claim(HOLDER, "/controller")
    sensor.frame()
    assert sensor.command(HOLDER, 0.5, late=0.99 * SENSOR_TIMEOUT).u == 0.5
    decision = sensor.command(HOLDER, 0.5, late=1.01 * SENSOR_TIMEOUT)
    assert (decision.send, decision.u, decision.event) == (True, 0.0, "blocked_silent_sensor")
    assert decision.counter == sensor.counter - 1       # it still answers its sample
    assert sensor.command(HOLDER, 0.0, late=1.0).event == ""       # zero always passes
    sup.sensor_timeout = 2.0                            # the bridge's run-time parameter
    assert sensor.command(HOLDER, 0.5, late=1.0).u == 0.5
    assert sup.holder is not None and sup.counts["blocked_silent_sensor"] == 1


def test_window_is_enforced_whoever_commands():
    sup, sensor = _trusted()
    sup.claim(HOLDER, "/controller")
    sensor.frame(0.65)
    assert sensor.command(HOLDER, 0.4).event == "window_blocked"
    assert sensor.command(HOLDER, -0.4).u == -0.4
    assert sensor.command(HOLDER, 7.0).event == "window_blocked"


@settings(max_examples=200, derandomize=True, deadline=None)
@given(st.lists(st.tuples(
    st.sampled_from(["good", "conflict", "jump", "init", "claim", "other_claim", "release",
                     "cmd", "other_cmd", "future", "late"]),
    st.floats(-0.7, 0.7), st.floats(-2.0, 2.0)), max_size=120))
def test_no_sequence_gives_current_unarmed_untrusted_silent_or_outward(events):
    sup = ValveSupervisor(CYCLE, WINDOW, 0.1, SENSOR_TIMEOUT, STATUS)
    sensor = Sensor(sup)
    holder = None
    for kind, angle, u in events:
        if kind == "good":
            sensor.frame(angle)
        elif kind == "conflict" and sup.newest is not None:
            sensor.frame(angle + 0.01, counter=sensor.counter - 1)
        elif kind == "jump":
            sensor.frame(angle, counter=sensor.counter + 5)
        elif kind == "init":
            sensor.frame(angle, status=1)
        elif kind in ("claim", "other_claim"):
            source = HOLDER if kind == "claim" else OTHER
            if sup.claim(source, kind):
                holder = source
        elif kind == "release" and sup.release(HOLDER):
            holder = None
        else:
            source = OTHER if kind == "other_cmd" else HOLDER
            stamp = sensor.stamp_ns() + (10**12 if kind == "future" else 0)
            late = 2 * SENSOR_TIMEOUT if kind == "late" else 0.0
            decision = sensor.command(source, u, stamp_ns=stamp, late=late)
            if decision.send and decision.u != 0.0:
                assert sup.holder is not None and sup.holder[0] == source == holder
                assert sup.trusted and kind not in ("future", "late")
                assert WINDOW.allows(sup.newest[1], decision.u)
                assert abs(decision.u) <= 1.0
        if sup.holder is None:
            holder = None
