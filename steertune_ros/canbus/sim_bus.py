"""A CAN bus the processes of one computer share for simulation, on loopback only.

python-can's ``virtual`` bus exists inside one process. ``sim_bus`` (``python -m
steertune_ros.canbus.sim_bus [--port P]``) serves one to other processes with python-can-remote:
every node that opens ``interface: remote``, ``channel: ws://127.0.0.1:P/`` gets a bus object
in the server process on the same virtual channel, so the simulated vehicle, the CAN bridge
and the recorder can each run as a process of their own, as on a vehicle. The server listens
on 127.0.0.1 only: no frame leaves the computer. Frames keep their sender's timestamp (the
virtual bus's ``preserve_timestamps``), so the simulated vehicle's frames carry simulated time
from process to process as they do within one; each client's ``can_filters`` apply on the
server.
"""

from __future__ import annotations

import logging
import signal
import sys

from ..cli import NO_RESULT, OK, ArgumentParser, one_line

__all__ = ["DEFAULT_PORT", "HOST", "channel_url", "serve", "main"]

HOST = "127.0.0.1"
DEFAULT_PORT = 54701
VIRTUAL_CHANNEL = "steertune_sim_bus"    # the server's in-process virtual bus


def channel_url(port: int = DEFAULT_PORT) -> str:
    """The ``channel`` of ``interface: remote`` that reaches the server on `port`."""
    return f"ws://{HOST}:{int(port)}/"


def serve(port: int = DEFAULT_PORT):
    """Return a python-can-remote server of one virtual bus on ``127.0.0.1:port`` (call its
    ``serve_forever``; ``server_port`` is the port bound, also where `port` is 0).

    Raises
    ------
    OSError
        The port cannot be bound (in use, not permitted).
    """
    from can_remote.server import RemoteServer
    return RemoteServer(host=HOST, port=int(port), interface="virtual",
                        channel=VIRTUAL_CHANNEL, preserve_timestamps=True)


def _interrupt(signum, frame):
    raise KeyboardInterrupt


def main(argv=None) -> int:
    parser = ArgumentParser(
        prog="sim_bus", description="Serve a CAN bus to the processes of this computer "
        f"(python-can-remote on {HOST}) for a simulated vehicle.")
    parser.add_argument("--port", type=int, default=DEFAULT_PORT,
                        help=f"TCP port on {HOST} (default {DEFAULT_PORT}; 0: any free one)")
    args = parser.parse_args(argv)
    if not 0 <= args.port <= 65535:
        parser.error(f"--port must be in 0..65535, got {args.port}")
    logging.getLogger("can_remote").setLevel(logging.WARNING)
    try:
        server = serve(args.port)
    except OSError as exc:
        print(f"sim_bus: cannot listen on {HOST}:{args.port}: {one_line(exc)}", file=sys.stderr)
        return NO_RESULT
    print(f"sim_bus: serving {channel_url(server.server_port)} (interface remote)", flush=True)
    signal.signal(signal.SIGTERM, _interrupt)       # a service manager's stop: exit 0
    try:
        server.serve_forever()
    except KeyboardInterrupt:
        pass
    finally:
        server.server_close()
    return OK


if __name__ == "__main__":
    sys.exit(main())
