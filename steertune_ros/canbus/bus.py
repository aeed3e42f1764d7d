"""Open python-can buses with uniform error handling.

On the vehicle the bridge uses ``interface='socketcan', channel='can0'``; tests and the lockstep
simulator use ``interface='virtual'``.  The bitrate of a SocketCAN device is a property of the
kernel interface (``ip link set can0 type can bitrate 500000``), not of the socket, and a
virtual bus has none, so `bitrate` is only forwarded to interfaces that configure the
controller themselves (PCAN, Kvaser, Vector, ...).
"""

from __future__ import annotations

import collections
import logging
import threading
import time

import can

from ..thread_names import name_os_thread

__all__ = [
    "BoundedReceiver",
    "BusConfigError",
    "BusError",
    "BUS_RELEASE_TIMEOUT",
    "RX_QUEUE_FRAMES",
    "bus_state_name",
    "open_bus",
    "release_bus",
    "FrameListener",
]

_LOG = logging.getLogger(__name__)

# The kernel (ip link) owns the bitrate of these, or there is no bitrate at all.
_NO_BITRATE_INTERFACES = frozenset({"socketcan", "virtual", "udp_multicast", "remote"})


class BusError(RuntimeError):
    """A CAN bus could not be opened or used."""


class BusConfigError(BusError, ValueError):
    """The arguments given to :func:`open_bus` are invalid."""


def open_bus(
    interface: str,
    channel: str,
    bitrate: int | None = None,
    *,
    receive_own_messages: bool = False,
    preserve_timestamps: bool = False,
    **kw,
) -> can.BusABC:
    """Open a python-can bus.

    Parameters
    ----------
    interface : str
        python-can interface name, e.g. ``'socketcan'`` or ``'virtual'``.
    channel : str
        Channel, e.g. ``'can0'``; for ``'virtual'`` any name (buses on the same name in one
        process see each other's frames).
    bitrate : int, optional
        Bit rate in bit/s, forwarded only to interfaces that set it themselves; ignored (with a
        log message) for ``socketcan`` and ``virtual``.
    receive_own_messages : bool
        Deliver frames sent by this bus object back to it.
    preserve_timestamps : bool
        ``'virtual'`` only: received frames keep the sender's ``timestamp`` instead of the
        send time, which lets a simulator carry simulated time in the frames.
    **kw
        Further keyword arguments for ``can.Bus`` (e.g. ``can_filters``, ``fd``).

    Returns
    -------
    can.BusABC
        Open bus; the caller shuts it down (it is a context manager).

    Raises
    ------
    BusConfigError
        Invalid arguments (also a ``ValueError``).
    BusError
        python-can or the OS refused to open the bus.
    """
    if not isinstance(interface, str) or not interface.strip():
        raise BusConfigError(f"interface must be a non-empty string, got {interface!r}")
    if not isinstance(channel, str) or not channel.strip():
        raise BusConfigError(f"channel must be a non-empty string, got {channel!r}")
    if "bustype" in kw:
        raise BusConfigError("use interface=, not the deprecated bustype=")
    args = dict(kw)
    if bitrate is not None:
        if isinstance(bitrate, bool) or not isinstance(bitrate, int) or bitrate <= 0:
            raise BusConfigError(f"bitrate must be a positive integer, got {bitrate!r}")
        if interface in _NO_BITRATE_INTERFACES:
            _LOG.info("bitrate %d ignored for interface %r (configure it with ip link)",
                      bitrate, interface)
        else:
            args["bitrate"] = bitrate
    if preserve_timestamps:
        if interface != "virtual":
            raise BusConfigError(
                f"preserve_timestamps is only supported by interface 'virtual', not {interface!r}"
            )
        args["preserve_timestamps"] = True
    try:
        return can.Bus(
            interface=interface,
            channel=channel,
            receive_own_messages=bool(receive_own_messages),
            **args,
        )
    except (can.CanError, OSError, ValueError, ImportError, TypeError) as exc:
        # ImportError: a backend whose driver library is missing; TypeError: bad kwargs.
        raise BusError(
            f"cannot open CAN bus interface={interface!r} channel={channel!r}: "
            f"{type(exc).__name__}: {exc}"
        ) from exc


def bus_state_name(bus: can.BusABC) -> str:
    """Return the controller state of `bus` as ``'ACTIVE'``, ``'PASSIVE'``, ``'ERROR'``.

    Parameters
    ----------
    bus : can.BusABC
        An open bus.

    Returns
    -------
    str
        The state name, or ``'UNKNOWN'`` if the interface cannot report it.
    """
    try:
        state = bus.state
    except (NotImplementedError, can.CanError, OSError, AttributeError):
        return "UNKNOWN"
    if isinstance(state, can.BusState) and state.name in ("ACTIVE", "PASSIVE", "ERROR"):
        return state.name
    return "UNKNOWN"


BUS_RELEASE_TIMEOUT = 2.0
"""Longest wait [s] for a bus to close: a network bus (python-can-remote) waits for its
server's answer to the close, which a server that is gone or stopped never sends."""


def release_bus(bus, timeout: float = BUS_RELEASE_TIMEOUT) -> bool:
    """Shut `bus` down, waiting at most `timeout` for it; True if it closed cleanly.

    A failing shutdown (a bus already broken) counts as released; one still waiting after
    `timeout` is left to the process's exit, which closes its sockets, so stopping a node never
    hangs on its peer.
    """
    def shut():
        try:
            bus.shutdown()
        except Exception as exc:  # noqa: BLE001 - any bus library's failure; it is released
            _LOG.debug("bus shutdown failed: %s: %s", type(exc).__name__, exc)

    closer = threading.Thread(target=shut, name="can-bus-release", daemon=True)
    closer.start()
    closer.join(timeout)
    if closer.is_alive():
        _LOG.warning("the CAN bus did not close within %g s; the process exit releases it",
                     timeout)
        return False
    return True


RX_QUEUE_FRAMES = 64   # received frames waiting for their handler; older ones are dropped


class BoundedReceiver:
    """Receive frames on one thread into a bounded queue and handle them on another.

    A bus delivers frames into a queue of its own (the kernel socket buffer on socketcan, an
    unbounded one on python-can's virtual bus). The reader thread only moves frames from there
    into a queue of `capacity` frames, which is cheap; the handler thread calls `on_frame` on
    each. When frames arrive faster than they are handled, the oldest waiting frame is dropped
    and counted (`dropped`): a flood costs the handler stale frames and latency, never
    unbounded memory or a backlog of old data handled as if it were new.

    A receive error is handed to `on_error` and the reader pauses `pause` seconds before it
    tries again, so a dead bus does not spin.

    Parameters
    ----------
    bus : can.BusABC
    on_frame : callable(can.Message)
    on_error : callable(Exception)
    capacity : int
        Largest number of frames waiting for the handler.
    pause : float
        Seconds to wait after a receive error [s].
    """

    def __init__(self, bus, on_frame, on_error, capacity: int = RX_QUEUE_FRAMES,
                 pause: float = 0.05):
        if capacity < 1:
            raise ValueError(f"capacity must be at least 1, got {capacity}")
        self._bus, self._on_frame, self._on_error = bus, on_frame, on_error
        self._capacity, self._pause = int(capacity), float(pause)
        self._queue = collections.deque()
        self._ready = threading.Condition()
        self._stopped = threading.Event()
        self.dropped = 0
        self._threads = [threading.Thread(target=target, name=name, daemon=True)
                         for target, name in ((self._read, "can-rx"),
                                              (self._handle, "can-rx-handler"))]
        for thread in self._threads:
            thread.start()

    def _read(self) -> None:
        name_os_thread()
        while not self._stopped.is_set():
            try:
                msg = self._bus.recv(timeout=0.05)
            except Exception as exc:  # noqa: BLE001 - any receive failure is the bus's
                if self._stopped.is_set():
                    return
                self._on_error(exc)
                self._stopped.wait(self._pause)
                continue
            if msg is None:
                continue
            with self._ready:
                if len(self._queue) >= self._capacity:
                    self._queue.popleft()
                    self.dropped += 1
                self._queue.append(msg)
                self._ready.notify()

    def _handle(self) -> None:
        name_os_thread()
        while True:
            with self._ready:
                while not self._queue and not self._stopped.is_set():
                    self._ready.wait(0.05)
                if self._stopped.is_set():
                    return
                msg = self._queue.popleft()
            self._on_frame(msg)

    def stop(self, timeout: float = 0.2) -> None:
        """Stop both threads (frames still waiting are not handled)."""
        self._stopped.set()
        with self._ready:
            self._ready.notify_all()
        for thread in self._threads:
            if thread is not threading.current_thread():
                thread.join(timeout)


class FrameListener(can.Listener):
    """A python-can listener that hands each frame to `on_frame` and a receive error to
    `on_error`.

    The :class:`can.Notifier` keeps its thread alive after an error it has handed to a listener
    and calls ``recv`` again at once; the pause after each error keeps a dead bus from spinning.

    Parameters
    ----------
    on_frame : callable(can.Message)
    on_error : callable(Exception)
    pause : float
        Seconds to wait after reporting an error [s].
    """

    def __init__(self, on_frame, on_error, pause: float = 0.05):
        self._on_frame = on_frame
        self._on_error = on_error
        self._pause = pause

    def on_message_received(self, msg: can.Message) -> None:
        self._on_frame(msg)

    def on_error(self, exc: Exception) -> None:
        self._on_error(exc)
        time.sleep(self._pause)

    def stop(self) -> None:
        pass
