"""Exit statuses and argument parsing shared by the command-line tools and node executables.

=====  ==============================================================================
 0     success: tuned and validated (autotune), replay passed, node shut down cleanly
 1     no result: autotune stopped before a tuning; replay's values moved; a node's bus or
       device failed while it ran
 2     autotune only: tuned and applied, but the validation sweep missed its limits
 64    usage or configuration error: a bad flag, params file, parameter value or vehicle
       config; nothing was started
 65    unreadable input data: a bag that cannot be read (or is not a steertune bag)
=====  ==============================================================================

Every error is reported as one line on stderr, never a traceback.
"""

from __future__ import annotations

import argparse
import sys

__all__ = ["OK", "NO_RESULT", "NOT_VALIDATED", "USAGE", "DATA", "ArgumentParser", "one_line"]

OK = 0
NO_RESULT = 1
NOT_VALIDATED = 2
USAGE = 64            # sysexits.h EX_USAGE
DATA = 65             # sysexits.h EX_DATAERR


class ArgumentParser(argparse.ArgumentParser):
    """argparse that exits with `USAGE` (argparse's own 2 is autotune's "not validated")."""

    def error(self, message: str):
        self.print_usage(sys.stderr)
        self.exit(USAGE, f"{self.prog}: error: {message}\n")


def one_line(exc: BaseException) -> str:
    """The message of `exc` on one line (rcl errors carry newlines and source locations)."""
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text.split(", at /")[0]        # rcl appends ", at <source file>:<line>" frames
