"""The command line as a process: ``irb6-plan`` (pyproject.toml's [project.scripts] names
:func:`run`), ``python -m irb6_plan`` and ``python -m irb6_plan.cli`` start here.

A termination signal during the start-up ends the process at once with the command line's one
line and status 130 (nothing has been written yet), not with a KeyboardInterrupt traceback from
the middle of an import nor with 143: :func:`start_up_guard` runs before the command line's
modules are imported, and :func:`irb6_plan.cli.main` replaces it with its own handlers before
it imports numpy. Importing this module, like importing the package, changes nothing.
"""

import os
import signal
import sys

from .errors import ERROR_PREFIX, EXIT_INTERRUPTED, INTERRUPTED, STOP_SIGNAL_NAMES


def start_up_guard() -> None:
    """Until :func:`irb6_plan.cli.main` takes over, each termination signal that is not ignored
    (``nohup``, a background job: those stay ignored) ends this process with the one line and
    :data:`~irb6_plan.errors.EXIT_INTERRUPTED`."""
    line = f"{ERROR_PREFIX}{INTERRUPTED}\n".encode()

    def stop(signum, frame):  # pragma: no cover - exercised by a subprocess test
        try:
            os.write(2, line)
        except OSError:  # no stderr (2>&-): the status says it
            pass
        os._exit(EXIT_INTERRUPTED)

    for name in STOP_SIGNAL_NAMES:
        sig = getattr(signal, name, None)
        if sig is not None and signal.getsignal(sig) is not signal.SIG_IGN:
            signal.signal(sig, stop)


def run() -> int:
    """The command line on ``sys.argv``, as this process's whole work: the start-up guard, then
    :func:`irb6_plan.cli.command_line`; returns the exit status."""
    start_up_guard()
    from .cli import command_line  # after the guard: its imports (24-54 ms, -X importtime) are start-up too

    return command_line()


if __name__ == "__main__":
    sys.exit(run())
