"""The command line's commands, one module each (``plan``, ``servo``, ``study``, ``dialog``,
``demo``, ``view``, ``plot``, ``bench``, ``examples``, ``init``, ``ik``, ``fk``): each has
``run(args) -> int``, its exit status.

:mod:`irb6_plan.cli` declares every command's options (argparse, light to import, so that
``--help`` is quick) and imports only the module of the command that runs, by its table of
commands. A command module imports what it uses at its top: the package's numpy-using modules
load when a command runs, never for ``--help`` or for another command.
"""

from __future__ import annotations

import sys

TOOL_FORM = "L6,LAMBDA6"
"""``--tool``'s one form (``view``, ``ik``, ``fk``): the tool's l6 and lambda6 [m] in one word, a comma
between (:func:`irb6_plan.commands.common.tool_option`). The command line also takes them as two
words, ``--tool L6 LAMBDA6``, and joins them into this form before argparse sees them
(:mod:`irb6_plan.cli`)."""


def err(line: str) -> None:
    """One line on stderr, if there is a stderr (``2>&-`` leaves none): never raises."""
    stream = sys.stderr
    if stream is None:
        return
    try:
        print(line, file=stream)
        stream.flush()
    except (OSError, ValueError):
        pass
