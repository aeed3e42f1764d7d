"""The operating system's name of the calling thread: its Python name.

Python 3.11 leaves every thread of a process named after the executable, so ``top -H``,
``ps -L`` and ``/proc/PID/task/TID/comm`` cannot tell the executor of the control nodes from
the CAN receiver on a busy onboard computer. The long-lived threads of the nodes (executors,
CAN receive, simulated vehicle) call this first. Linux keeps 15 bytes of the name; elsewhere,
or where ``/proc`` is not writable, the name stays as it was.
"""

from __future__ import annotations

import threading

__all__ = ["name_os_thread"]


def name_os_thread() -> None:
    """Give the calling thread's Python name to the OS thread (Linux; a no-op elsewhere)."""
    name = threading.current_thread().name.encode(errors="replace")[:15]
    try:
        with open(f"/proc/self/task/{threading.get_native_id()}/comm", "wb") as comm:
            comm.write(name)
    except OSError:
        pass
