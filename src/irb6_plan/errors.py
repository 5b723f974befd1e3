"""The package's exceptions: one base, subclasses that keep the offending values."""

from __future__ import annotations

__all__ = [
    "ConstraintError",
    "CorrectionError",
    "FulcrumBoundError",
    "KinematicsInputError",
    "PlanError",
    "ResourceError",
    "STOP_SIGNAL_NAMES",
    "Terminated",
    "ServoError",
    "SingularStateError",
    "TaskError",
    "TubeError",
    "UnreachableError",
    "escape",
    "printable",
    "show_value",
]

EXIT_OK = 0
EXIT_INTERNAL = 1
"""An unexpected exception: a bug (the message asks for a report)."""
EXIT_BAD_INPUT = 2
"""Bad input of any kind, or a task that cannot be planned (infeasible, too large)."""
EXIT_STRICT = 3
"""``plan --strict`` refused a plan that is not executable as it stands."""
EXIT_OS_ERROR = 4
"""The operating system refused: disk full, read-only folder, permission, a broken stream."""
EXIT_INTERRUPTED = 130
"""Interrupted by SIGINT (Ctrl-C), SIGTERM, SIGHUP or SIGQUIT; nothing was written."""
ERROR_PREFIX = "irb6-plan: error: "
"""The start of the command line's one line on stderr for every error."""
INTERRUPTED = "interrupted; no output file was written"
"""What the command line says when it ends with :data:`EXIT_INTERRUPTED`."""
STOP_SIGNAL_NAMES = ("SIGINT", "SIGTERM", "SIGHUP", "SIGQUIT")
"""The termination signals a shell or a supervisor sends: each ends a command-line run with
:data:`EXIT_INTERRUPTED`, and the writers hold them back across their renames."""

SHOWN_CHARS = 60
"""Longer values are shortened in messages to about this many characters, with their length."""


def printable(text: str, keep: str = "") -> str:
    """``text`` with every character that is not printable (ESC, a newline, U+202E) escaped as
    repr writes it (\\x1b, \\n, \\u202e), but those in ``keep``."""
    return "".join(c if c.isprintable() or c in keep else repr(c)[1:-1] for c in text)


def escape(text: object, limit: int = SHOWN_CHARS) -> str:
    """``text`` for a one-line message: every control or other non-printable character escaped
    as repr does (a newline as \\n, ESC as \\x1b), shortened beyond ``limit`` characters
    (with an ellipsis and the full length)."""
    s = str(text)
    long = len(s) > limit
    out = printable(s[:limit] if long else s)
    return f"{out}… ({len(s)} characters)" if long else out


def _int_text(v: int) -> str:
    bits = abs(v).bit_length()
    if bits <= 64:
        return repr(v)
    sign = "-" if v < 0 else ""
    if bits < 13000:  # str() of ints above 4300 digits is refused by Python itself
        s = str(abs(v))
        if len(s) <= 24:
            return sign + s
        return f"{sign}{s[:12]}… (an integer of {len(s)} digits)"
    return f"{sign}(an integer of about {int(bits * 0.30102999566) + 1} digits)"


def _short(v, depth: int, budget: list) -> str:
    if budget[0] <= 0:
        return "…"
    if v is None or isinstance(v, (bool, float)):
        s = repr(v)
    elif isinstance(v, int):
        s = _int_text(v)
    elif isinstance(v, str):
        if len(v) > SHOWN_CHARS:
            s = repr(v[:SHOWN_CHARS])[:-1] + f"…' ({len(v)} characters)"
        else:
            s = repr(v)
    elif isinstance(v, (list, tuple)):
        if depth >= 3:
            s = "[…]" if v else "[]"
        else:
            items = [_short(x, depth + 1, budget) for x in v[:4]]
            more = f", … ({len(v)} items)" if len(v) > 4 else ""
            s = "[" + ", ".join(items) + more + "]"
    elif isinstance(v, dict):
        if depth >= 3:
            s = "{…}" if v else "{}"
        else:
            keys = list(v)[:4]
            items = [f"{escape(k, 20)} = {_short(v[k], depth + 1, budget)}" for k in keys]
            more = f", … ({len(v)} keys)" if len(v) > 4 else ""
            s = "{ " + ", ".join(items) + more + " }"
    else:
        s = escape(repr(v))
    budget[0] -= len(s)
    return s


def show_value(value: object) -> str:
    """A value as a message shows it: repr-like (strings quoted, control characters escaped),
    long strings, big integers, long or deeply nested lists and tables shortened (never a
    300-digit echo, never a 2 MB value)."""
    try:
        s = _short(value, 0, [4 * SHOWN_CHARS])
    except Exception:  # pragma: no cover - a value whose repr fails
        s = f"<{type(value).__name__}>"
    return escape(s, 3 * SHOWN_CHARS) if len(s) > 3 * SHOWN_CHARS else "".join(
        c if c.isprintable() else repr(c)[1:-1] for c in s)


def fixed(value: float, digits: int = 3) -> str:
    """``value`` with ``digits`` decimals, as messages and the summary print angles and lengths:
    a value that rounds to zero is printed 0.000, never -0.000."""
    text = f"{value:.{digits}f}"
    return text[1:] if text.startswith("-") and float(text) == 0.0 else text


class Terminated(Exception):
    """A termination signal (SIGTERM, SIGHUP, SIGQUIT) arrived: the command line's handlers
    raise it, as Python raises KeyboardInterrupt for SIGINT."""


class PlanError(Exception):
    """Base class of every error irb6_plan raises on purpose."""


class KinematicsInputError(PlanError, ValueError):
    """An array handed to a kinematics function has the wrong shape or non-finite values."""


class UnreachableError(PlanError):
    """A pose lies outside the working space (reach or joint limits).

    ``nearest`` holds the nearest admissible pose found (a 4x4 matrix) when one is known;
    ``reason`` is the message without it (what the placement study tabulates). Where finding
    it is a search (``find_nearest() -> (pose, words added to the message)``: a planned MFP's),
    the search runs when the message or ``nearest`` is first read, not when the error is raised.
    """

    def __init__(self, message: str, *, nearest=None, where: str = "", find_nearest=None) -> None:
        super().__init__(message)
        self.reason = message
        self.where = where
        self._nearest, self._find, self._more = nearest, find_nearest, ""

    def _found(self) -> None:
        if self._find is not None:
            find, self._find = self._find, None
            try:
                self._nearest, self._more = find()
            except (PlanError, ValueError, ArithmeticError) as exc:  # the message must still print
                self._more = f"; no nearest admissible pose was found ({exc})"

    @property
    def nearest(self):
        self._found()
        return self._nearest

    def __str__(self) -> str:
        self._found()
        return self.reason + self._more


class ConstraintError(PlanError):
    """A pose violates the 5-DOF constraint equation beyond the tolerance.

    ``residual_m`` is the constraint residual [m]; ``nearest`` the nearest pose (4x4) that
    satisfies the constraint, found by turning the orientation about the column axis.
    """

    def __init__(self, message: str, *, residual_m: float, nearest=None, where: str = "") -> None:
        super().__init__(message)
        self.residual_m = residual_m
        self.nearest = nearest
        self.where = where


class SingularStateError(PlanError):
    """A singular state was met and the policy is "error" (or the user gave up)."""

    def __init__(self, message: str, *, where: str = "", alternatives=None) -> None:
        super().__init__(message)
        self.where = where
        self.alternatives = alternatives


class TaskError(PlanError):
    """A task file (or dialog answer) is malformed: names the file, the key and the value."""

    def __init__(self, message: str, *, file: str = "", key: str = "", value: object = None):
        self.file = file
        self.key = key
        self.value = value
        self.reason = message
        """The message without the file, the key and the value (to name them anew)."""
        where = f"{escape(file, 4096)}: " if file else ""
        keypart = f"key '{escape(key)}'" if key else ""
        valpart = f" = {show_value(value)}" if value is not None else ""
        prefix = f"{where}{keypart}{valpart}: " if (keypart or valpart) else where
        super().__init__(f"{prefix}{message}")


class FulcrumBoundError(PlanError):
    """Planning would produce more fulcrums than the stated bound ``max_fulcrums``."""


class ResourceError(PlanError):
    """The task would need more memory than the machine has (the estimate is in the message)."""


class TubeError(PlanError):
    """The motion between two fulcrums cannot be kept inside the tube of diameter DP."""


class CorrectionError(PlanError):
    """No continuous working-space correction exists, or the largest one exceeds
    ``generation.max_correction``: the task is infeasible as given."""


class ServoError(PlanError):
    """No certified setpoint stream: the smoothed path leaves the tube or the joint limits however
    it is refined, TOPP-RA finds no time law, or the period asks for too many setpoints."""


class CollisionError(PlanError):
    """A fulcrum, or the motion between two fulcrums, comes closer to an obstacle (or the tool
    to the arm) than ``generation.clearance``: outside the working space. ``violations`` lists
    each one found (rows, time [s], the pair, the distance [m])."""

    def __init__(self, message: str, *, violations=()) -> None:
        super().__init__(message)
        self.violations = list(violations)
