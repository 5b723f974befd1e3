"""The paper's question sequence (Section 2) for ``irb6-plan dialog``.

Order: l6 and λ6; the number of MFPs; for each MFP its coordinates and time, whether its
orientation is defined, whether it is computed in a frame (Cartesian, cylindrical, spherical)
and its Euler angles, or Ψ for a nondefined one; after each MFP but the last, the shape and
ΔT of the segment that follows; then DP and DF (DF = 360° is taken when an orientation is
nondefined), the kind of generation and DFW for rough and accurate generation. A wrong
answer is asked again; the answers become a task file in the documented format.
"""

from __future__ import annotations

import math
import sys
from typing import Callable

import numpy as np

from .errors import PlanError, TaskError
from .kinematics import Tool
from .params import IRB6
from .plan2.mfp import resolve_mfp
from .task import (
    FRAMES,
    GENERATION_KINDS,
    MAX_MFP,
    MIN_MFP,
    SHAPES,
    DefinedOrientation,
    Generation,
    MainFulcrum,
    NondefinedOrientation,
    Orientation,
    Segment,
    Task,
)
from .task_io import task_to_toml

__all__ = ["MAX_ANSWERS", "MAX_ANSWER_CHARS", "MAX_DIALOG_CHARS", "ask_chooser", "bounded_input", "run_dialog"]

DIALOG = "<dialog>"
"""The task's source, and the file its errors name, when the dialog builds it."""

MAX_ANSWERS = 20
"""How many answers in a row a question takes that are not accepted before the dialog stops
(exit 2): a person retypes a few times; a stream that keeps answering wrong (``yes |``) is
not a person, and would otherwise be asked for ever."""


MAX_ANSWER_CHARS = 1000
"""The longest answer line [characters]: an answer is a few numbers (three coordinates are
some 60 characters); a longer line is not typed (``dialog < /dev/zero`` has no line end)."""
MAX_DIALOG_CHARS = 2**20
"""The most a dialog reads from its input in all [characters]: a whole dialog of 50 MFPs with
every answer retyped a few times is some 100 kB."""


def bounded_input(stream=None, out=None) -> Callable[[str], str]:
    """An ``input`` for the dialog that reads at most :data:`MAX_ANSWER_CHARS` a line and
    :data:`MAX_DIALOG_CHARS` in all from ``stream`` (default: standard input; a terminal keeps
    its line editing), writing each prompt to ``out`` (default: standard output). EOFError at
    the end of the input; a PlanError (exit 2) past a bound, before more is read."""
    read = [0]

    def ask(prompt: str) -> str:
        src = sys.stdin if stream is None else stream
        if src is None:
            raise EOFError
        if stream is None and src.isatty():
            line = input(prompt) + "\n"
        else:
            dst = sys.stdout if out is None else out
            dst.write(prompt)
            dst.flush()
            line = src.readline(MAX_ANSWER_CHARS + 1)
            if not line:
                raise EOFError
        read[0] += len(line)
        if len(line) > MAX_ANSWER_CHARS and (len(line) > MAX_ANSWER_CHARS + 1 or not line.endswith("\n")):
            raise PlanError(f"dialog: an answer is longer than {MAX_ANSWER_CHARS} characters (MAX_ANSWER_CHARS); "
                            "nothing was written")
        if read[0] > MAX_DIALOG_CHARS:
            raise PlanError(f"dialog: the answers are more than {MAX_DIALOG_CHARS} characters in all "
                            "(MAX_DIALOG_CHARS); nothing was written")
        return line.rstrip("\n")

    return ask


def _too_many(what: str, last: str) -> PlanError:
    return PlanError(f"dialog: {what}: {MAX_ANSWERS} answers in a row were not accepted (the last: {last}); "
                     "nothing was written")


class _Asker:
    def __init__(self, input_fn: Callable[[str], str], print_fn: Callable[..., None]) -> None:
        self.input = input_fn
        self.print = print_fn

    def ask(self, prompt: str, parse):
        why = ""
        for _ in range(MAX_ANSWERS):
            answer = self.input(f"{prompt}: ").strip()
            try:
                return parse(answer)
            except ValueError as exc:
                why = str(exc)
                self.print(f"  not accepted: {why}")
        raise _too_many(repr(prompt.strip()), why)

    def number(self, prompt: str, *, positive=False, nonneg=False, greater=None) -> float:
        def parse(s: str) -> float:
            v = _to_float(s)
            if not math.isfinite(v):
                raise ValueError(f"{s!r} is not finite")
            if positive and v <= 0:
                raise ValueError(f"{s!r} must be > 0")
            if nonneg and v < 0:
                raise ValueError(f"{s!r} must be >= 0")
            if greater is not None and v <= greater:
                raise ValueError(f"{s!r} must be greater than {greater!r}")
            return v

        return self.ask(prompt, parse)

    def numbers(self, prompt: str, n: int) -> list[float]:
        def parse(s: str) -> list[float]:
            parts = s.replace(",", " ").split()
            if len(parts) != n:
                raise ValueError(f"give {n} numbers separated by spaces or commas")
            vals = [_to_float(x) for x in parts]
            if not all(math.isfinite(v) for v in vals):
                raise ValueError("numbers must be finite")
            return vals

        return self.ask(prompt, parse)

    def choice(self, prompt: str, options: tuple[str, ...]) -> str:
        def parse(s: str) -> str:
            s = s.lower()
            matches = [o for o in options if o.startswith(s)] if s else []
            if len(matches) != 1:
                raise ValueError(f"answer one of {', '.join(options)}")
            return matches[0]

        return self.ask(f"{prompt} ({'/'.join(options)})", parse)

    def yes(self, prompt: str) -> bool:
        return self.choice(prompt, ("yes", "no")) == "yes"


def run_dialog(input_fn: Callable[[str], str] = input, print_fn: Callable[..., None] = print, *,
               robot=None) -> tuple[Task, str]:
    """Ask the paper's questions; return the validated task and its TOML text. ``robot`` (a
    :class:`~irb6_plan.params.Robot`, default :data:`~irb6_plan.params.IRB6`): the arm the task
    is for, named in the banner, whose working space checks each MFP as it is entered, and
    written as the task's ``[robot]``."""
    robot = IRB6 if robot is None else robot
    a = _Asker(input_fn, print_fn)
    print_fn(f"PLAN2 for the {robot.name} ({robot.title}): defined kinematics of a task")
    l6 = a.number("l6, tool offset along the flange's x axis [m]")
    lam6 = a.number("lambda6, tool length along the roll axis [m]", nonneg=True)
    n = int(a.ask(f"number of main fulcrums MFP ({MIN_MFP}..{MAX_MFP})", _int_in(MIN_MFP, MAX_MFP)))
    fulcrums: list[MainFulcrum] = []
    segments: list[Segment] = []
    last_t = None
    tool = Tool(l6, lam6)
    for i in range(n):
        print_fn(f"MFP {i + 1} of {n}")
        for _ in range(MAX_ANSWERS):  # the paper checks each MFP as soon as it is entered
            fulcrum, why = _entered_mfp(a, i, last_t, tool, robot)
            if not why:
                break
            print_fn(f"  not accepted: {why}; MFP {i + 1} again")
        else:
            raise _too_many(f"MFP {i + 1}", why)
        last_t = fulcrum.time_s
        fulcrums.append(fulcrum)
        if i < n - 1:
            shape = a.choice(f"  shape of the segment to MFP {i + 2}", SHAPES)
            segments.append(Segment(shape, a.number("  discretisation time dT of the segment [s]", positive=True)))
    dp = a.number("admissible position error DP [m]", positive=True)
    if any(isinstance(f.orientation, NondefinedOrientation) for f in fulcrums):
        print_fn("DF = 360 deg (an orientation is nondefined)")
        df = 360.0
    else:
        df = a.ask("admissible orientation error DF [deg]", _float_in(0.0, 360.0))
    kind = a.choice("kind of generation", GENERATION_KINDS)
    dfw = None if kind == "free" else a.ask("orientation error DFW that sets the division of the actuator "
                                            "coordinates between fulcrums [deg]", _float_in(0.0, 360.0))
    try:
        task = Task(tool, Generation(kind, dp, df, dfw), tuple(fulcrums), tuple(segments), DIALOG, robot=robot)
    except TaskError as exc:  # a bound the answers' own checks do not know (DP, l6 within ±100 m): named as a file's
        raise TaskError(exc.reason, file=DIALOG, key=exc.key, value=exc.value) from None
    return task, task_to_toml(task)


def _ask_mfp(a: _Asker, last_t) -> MainFulcrum:
    """One MFP's questions: position, time, and the orientation (defined and given, defined and
    computed in a frame of Figure 1, or nondefined)."""
    pos = tuple(a.numbers("  x y z of the tool point [m]", 3))
    t = a.number("  time T [s]", nonneg=True, greater=last_t)
    return MainFulcrum(pos, t, _ask_orientation(a))


def _ask_orientation(a: _Asker) -> Orientation:
    if a.yes("  is the orientation defined?"):
        if a.yes("  is it to be computed in a coordinate system?"):
            frame = a.choice("  which coordinate system", FRAMES)
            # Computed: the tool frame is the frame of Figure 1 at the point (Φ = Θ = Ψ = 0 in it).
            return DefinedOrientation((0.0, 0.0, 0.0), frame)
        return DefinedOrientation(tuple(a.numbers("  Euler angles Phi Theta Psi [deg]", 3)))
    return NondefinedOrientation(a.number("  Psi (Phi and Theta follow the position) [deg]"))


MFP_CHECK_TOL_M = 1e-3
"""The constraint tolerance [m] of the dialog's check of each MFP as it is entered (DP is asked
only at the end; planning checks again with the task's own tolerance, DP/2 by default)."""


def _entered_mfp(a: _Asker, i: int, last_t, tool: Tool, robot=None) -> tuple[MainFulcrum | None, str]:
    """MFP i as entered, and why it cannot be planned on ``robot`` (its record's bounds, the
    constraint equation, its working space), or ''."""
    try:
        fulcrum = _ask_mfp(a, last_t)
        resolve_mfp(i, fulcrum, tool, MFP_CHECK_TOL_M, f"MFP {i + 1}", robot=robot)
    except PlanError as exc:  # a TaskError of the records too: the MFP is asked again
        return None, str(exc)
    return fulcrum, ""


def _to_float(s: str) -> float:
    try:
        return float(s)
    except ValueError:
        raise ValueError(f"{s!r} is not a number") from None


def _int_in(lo: int, hi: int):
    def parse(s: str) -> int:
        try:
            v = int(s)
        except ValueError:
            raise ValueError(f"{s!r} is not a whole number") from None
        if not lo <= v <= hi:
            raise ValueError(f"{v} is not in {lo}..{hi}")
        return v

    return parse


def _float_in(lo: float, hi: float):
    def parse(s: str) -> float:
        v = _to_float(s)
        if not (math.isfinite(v) and lo < v <= hi):
            raise ValueError(f"{s!r} must be in ({lo:g}, {hi:g}]")
        return v

    return parse


def ask_chooser(input_fn: Callable[[str], str], print_fn: Callable[..., None]):
    """A chooser for singular states that announces the state and asks the user (as PLAN2 does)."""

    def choose(q) -> int:
        print_fn(f"singular state at {q.where}: {', '.join(q.states) or 'several solutions'}")
        print_fn("  previous link coordinates [deg]: " + " ".join(f"{v:.4f}" for v in np.rad2deg(q.previous)))
        for k, alt in enumerate(q.alternatives):
            label = f"{q.labels[k]}: " if q.labels else ""
            coords = "" if np.isnan(alt).all() else " ".join(f"{v:.4f}" for v in np.rad2deg(alt))
            print_fn(f"  [{k}] {label}{coords}")
        prompt = "  which alternative is to be accepted" if q.labels else "  which link coordinates are to be accepted"
        return int(_Asker(input_fn, print_fn).ask(prompt, _int_in(0, len(q.alternatives) - 1)))

    return choose
