"""The paper's question sequence (Section 2) for ``irb6-plan dialog``, in plain words.

Order: l6 and λ6; DP (asked first, so that each MFP is checked as it is typed with the
tolerance its task will use, :attr:`~irb6_plan.task.Generation.effective_constraint_tol_m`);
the number of MFPs; for each MFP its coordinates and time, whether its orientation is given,
whether it is taken from the axes of a frame at the point (Cartesian, cylindrical, spherical)
or typed as Euler angles (Φ may be ``auto``), or Ψ alone; after each MFP but the last, the
shape and ΔT of the segment that follows; then DF (360° where an orientation is not given;
checked against every MFP), the kind of generation and DFW for rough and accurate
generation. Each question shows a [default], the answer of the paper's example
(:data:`DEFAULTS_EXAMPLE`), which Enter takes. A wrong answer, and an MFP that cannot be
planned, is asked again at once; the answers become a task file in the documented format.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from typing import Callable

import numpy as np

from .errors import ConstraintError, PlanError, TaskError
from .kinematics import Tool
from .params import IRB6
from .plan2.mfp import resolve_mfp
from .task import (
    FRAMES,
    GENERATION_KEYS,
    GENERATION_KINDS,
    MAX_MFP,
    MIN_MFP,
    SEGMENT_KEYS,
    SHAPES,
    TOOL_KEYS,
    DefinedOrientation,
    Generation,
    MainFulcrum,
    NondefinedOrientation,
    Orientation,
    Segment,
    Task,
)
from .task_io import dp_problem, example_path, load_task, task_to_toml

__all__ = ["AUTO", "DEFAULTS_EXAMPLE", "MAX_ANSWERS", "MAX_ANSWER_CHARS", "MAX_DIALOG_CHARS", "ask_chooser",
           "bounded_input", "run_dialog"]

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


DEFAULTS_EXAMPLE = "paper_example"
"""The shipped example whose answers the dialog offers as its defaults: Enter to every
question gives the paper's example (Section 3)."""


class _Asker:
    def __init__(self, input_fn: Callable[[str], str], print_fn: Callable[..., None]) -> None:
        self.input = input_fn
        self.print = print_fn

    def ask(self, prompt: str, parse, default: str | None = None):
        """``parse`` of the answer; an empty answer takes ``default`` (shown as [default])."""
        why = ""
        shown = f" [{default}]" if default is not None else ""
        for _ in range(MAX_ANSWERS):
            answer = self.input(f"{prompt}{shown}: ").strip()
            if not answer and default is not None:
                answer = default
            try:
                return parse(answer)
            except ValueError as exc:
                why = str(exc)
                self.print(f"  not accepted: {why}")
        raise _too_many(repr(prompt.strip()), why)

    def number(self, prompt: str, *, nonneg=False, greater=None, default: float | None = None) -> float:
        def parse(s: str) -> float:
            v = _to_float(s)
            if not math.isfinite(v):
                raise ValueError(f"{s!r} is not finite")
            if nonneg and v < 0:
                raise ValueError(f"{s!r} must be >= 0")
            if greater is not None and v <= greater:
                raise ValueError(f"{s!r} must be greater than {greater!r}")
            return v

        return self.ask(prompt, parse, _shown(default))

    def key(self, prompt: str, keys, name: str, table: str, default: float | None = None,
            problem: Callable[[float], str | None] | None = None) -> float:
        """A number checked by the task's own declaration of key ``table.name`` (its bounds),
        and by ``problem`` (why a value is refused, or None) where the file's reader checks more."""
        key = next(k for k in keys if k.toml == name)

        def parse(s: str) -> float:
            v = _to_float(s)
            try:
                key.check(f"{table}.{name}", v)
            except TaskError as exc:
                raise ValueError(str(exc)) from None
            why = problem(v) if problem is not None else None
            if why:
                raise ValueError(f"{table}.{name} = {v:g} {why}")
            return v

        return self.ask(prompt, parse, _shown(default))

    def numbers(self, prompt: str, n: int, default=None, auto_first: bool = False) -> list:
        """``n`` numbers; with ``auto_first`` the first may be the word ``auto`` (kept as the string)."""
        def parse(s: str) -> list:
            parts = s.replace(",", " ").split()
            if len(parts) != n:
                raise ValueError(f"give {n} numbers separated by spaces or commas")
            auto = auto_first and parts[0].lower() == AUTO
            vals = [AUTO] * auto + [_to_float(x) for x in parts[auto:]]
            if not all(math.isfinite(v) for v in vals[auto:]):
                raise ValueError("numbers must be finite")
            return vals

        return self.ask(prompt, parse, None if default is None else " ".join(map(_shown, default)))

    def choice(self, prompt: str, options: tuple[str, ...], default: str | None = None) -> str:
        def parse(s: str) -> str:
            s = s.lower()
            matches = [o for o in options if o.startswith(s)] if s else []
            if len(matches) != 1:
                raise ValueError(f"answer one of {', '.join(options)}")
            return matches[0]

        return self.ask(f"{prompt} ({'/'.join(options)})", parse, default)

    def yes(self, prompt: str, default: bool | None = None) -> bool:
        return self.choice(prompt, ("yes", "no"), None if default is None else ("yes" if default else "no")) == "yes"


AUTO = "auto"
"""The word for Φ that the constraint equation is to choose (as a task file's ``"auto"``)."""


def _shown(v) -> str | None:
    """A default as the user would type it (a float's shortest form)."""
    return None if v is None else (v if isinstance(v, str) else format(float(v), ".12g"))


def _default(items, i: int):
    """Item ``i`` of the defaults' records, or None past their end."""
    return items[i] if i < len(items) else None


def run_dialog(input_fn: Callable[[str], str] = input, print_fn: Callable[..., None] = print, *,
               robot=None, defaults: Task | None = None) -> tuple[Task, str]:
    """Ask the paper's questions; return the validated task and its TOML text. ``robot`` (a
    :class:`~irb6_plan.params.Robot`, default :data:`~irb6_plan.params.IRB6`): the arm the task
    is for, named in the banner, whose working space checks each MFP as it is entered, and
    written as the task's ``[robot]``. ``defaults``: the task whose answers are offered (Enter
    takes them; default the example :data:`DEFAULTS_EXAMPLE`)."""
    robot = IRB6 if robot is None else robot
    d = load_task(example_path(DEFAULTS_EXAMPLE)) if defaults is None else defaults
    a = _Asker(input_fn, print_fn)
    print_fn(f"PLAN2 for the {robot.name} ({robot.title}): defined kinematics of a task")
    print_fn("Enter takes the answer in [brackets] (the paper's example, Section 3).")
    tool = Tool(a.key("l6, tool offset along the flange's x axis [m]", TOOL_KEYS, "l6", "tool", d.tool.l6),
                a.key("lambda6, tool length along the roll axis [m]", TOOL_KEYS, "lambda6", "tool", d.tool.lambda6))
    # bounded as a rough or accurate task's (the kind is asked later; a free task with a wider DP
    # is a task file's choice)
    dp = a.key("admissible position error DP, the diameter of the tube around the path [m]", GENERATION_KEYS,
               "DP", "generation", d.generation.dp_m, problem=lambda v: dp_problem(v, "rough", robot))
    tol = Generation("free", dp, 360.0, None).effective_constraint_tol_m  # the task's own tolerance
    n = int(a.ask(f"number of main fulcrums MFP ({MIN_MFP}..{MAX_MFP})", _int_in(MIN_MFP, MAX_MFP),
                  str(len(d.fulcrums))))
    fulcrums, segments = _ask_fulcrums(a, n, _Check(tool, tol, robot), d)
    df = _ask_df(a, fulcrums, _Check(tool, tol, robot), d)
    kind = a.choice("kind of generation", GENERATION_KINDS, d.generation.kind)
    dfw = None if kind == "free" else a.key("orientation error DFW that sets the division of the actuator "
                                            "coordinates between fulcrums [deg]", GENERATION_KEYS, "DFW",
                                            "generation", d.generation.dfw_deg)
    try:
        task = Task(tool, Generation(kind, dp, df, dfw), tuple(fulcrums), tuple(segments), DIALOG, robot=robot)
    except TaskError as exc:  # a bound the answers' own checks do not know: named as a file's
        raise TaskError(exc.reason, file=DIALOG, key=exc.key, value=exc.value) from None
    return task, task_to_toml(task)


@dataclass(frozen=True)
class _Check:
    """What an MFP is checked against as it is entered: the tool, the constraint tolerance [m]
    the task will use, and the arm's working space."""

    tool: Tool
    tol_m: float
    robot: object

    def why(self, i: int, fulcrum: MainFulcrum, df_deg: float | None = None) -> str:
        """Why MFP ``i`` cannot be planned (with DF [deg] if given), or ''."""
        df = None if df_deg is None else math.radians(df_deg)
        try:
            resolve_mfp(i, fulcrum, self.tool, self.tol_m, f"MFP {i + 1}", df, robot=self.robot)
        except ConstraintError as exc:
            o = fulcrum.orientation
            auto = o.defined and o.frame == "cartesian" and not o.phi_auto
            return str(exc) + ("; or give Phi as auto (the Phi that satisfies it)" if auto else "")
        except PlanError as exc:  # out of reach, outside the working space
            return str(exc)
        return ""


def _ask_fulcrums(a: _Asker, n: int, check: _Check, d: Task) -> tuple[list[MainFulcrum], list[Segment]]:
    """The MFPs, each checked as it is entered (asked again until it can be planned), and the
    segments between them."""
    fulcrums: list[MainFulcrum] = []
    segments: list[Segment] = []
    last_t = None
    for i in range(n):
        a.print(f"MFP {i + 1} of {n}")
        for _ in range(MAX_ANSWERS):  # the paper checks each MFP as soon as it is entered
            fulcrum, why = _entered_mfp(a, i, last_t, _default(d.fulcrums, i))
            why = why or check.why(i, fulcrum)
            if not why:
                break
            a.print(f"  not accepted: {why}; MFP {i + 1} again")
        else:
            raise _too_many(f"MFP {i + 1}", why)
        last_t = fulcrum.time_s
        fulcrums.append(fulcrum)
        if i < n - 1:
            seg = _default(d.segments, i)
            shape = a.choice(f"  shape of the segment to MFP {i + 2}", SHAPES, seg and seg.shape)
            dt = a.key("  discretisation time dT of the segment [s]", SEGMENT_KEYS, "dT", "segment", seg and seg.dt_s)
            segments.append(Segment(shape, dt))
    return fulcrums, segments


def _ask_df(a: _Asker, fulcrums: list[MainFulcrum], check: _Check, d: Task) -> float:
    """DF [deg] (360 where an orientation is not given), asked again while an MFP's Φ would
    turn by more than it to satisfy the constraint."""
    if any(isinstance(f.orientation, NondefinedOrientation) for f in fulcrums):
        a.print("DF = 360 deg (an orientation is not given)")
        return 360.0
    key = next(k for k in GENERATION_KEYS if k.toml == "DF")

    def parse(s: str) -> float:
        v = _to_float(s)
        try:
            key.check("generation.DF", v)
        except TaskError as exc:
            raise ValueError(str(exc)) from None
        why = next(filter(None, (check.why(i, f, v) for i, f in enumerate(fulcrums))), "")
        if why:
            raise ValueError(why)
        return v

    return a.ask("admissible orientation error DF [deg]", parse, _shown(d.generation.df_deg))


def _ask_mfp(a: _Asker, last_t, d: MainFulcrum | None) -> MainFulcrum:
    """One MFP's questions: position, time, and the orientation (given as Euler angles, taken
    from the axes of a frame at the point, or only Ψ). ``d``: the default MFP, or None."""
    pos = tuple(a.numbers("  x y z of the tool point [m]", 3, d and d.position_m))
    t = a.number("  time T [s]", nonneg=True, greater=last_t, default=d and d.time_s)
    return MainFulcrum(pos, t, _ask_orientation(a, d and d.orientation))


def _ask_orientation(a: _Asker, d: Orientation | None) -> Orientation:
    given = a.yes("  is the tool's orientation given here? (no: only Psi, the turn about the tool's axis; "
                  "Phi and Theta follow the position)", d and d.defined)
    if given:
        framed = isinstance(d, DefinedOrientation) and d.frame != "cartesian" and d.euler_deg == (0.0, 0.0, 0.0)
        if a.yes("  point the tool along the axes of a frame at the point (cartesian, cylindrical or spherical) "
                 "instead of typing Euler angles?", None if d is None else framed):
            frame = a.choice("  which frame", FRAMES, d.frame if framed else None)
            # The tool frame is that frame at the point (Φ = Θ = Ψ = 0 in it).
            return DefinedOrientation((0.0, 0.0, 0.0), frame)
        e = d.euler_deg if isinstance(d, DefinedOrientation) and not framed else None
        if e is not None and d.phi_auto:
            e = (AUTO, *e[1:])
        phi, theta, psi = a.numbers(f"  Euler angles Phi Theta Psi [deg] (Phi may be {AUTO}: the Phi that the "
                                    "5-axis arm can reach)", 3, e, auto_first=True)
        auto = phi == AUTO
        return DefinedOrientation((0.0 if auto else phi, theta, psi), phi_auto=auto)
    psi = d.psi_deg if isinstance(d, NondefinedOrientation) else None
    return NondefinedOrientation(a.number("  Psi, the turn about the tool's axis [deg]", default=psi))


def _entered_mfp(a: _Asker, i: int, last_t, d: MainFulcrum | None) -> tuple[MainFulcrum | None, str]:
    """MFP i as entered, or why its records refuse it (their bounds)."""
    try:
        return _ask_mfp(a, last_t, d), ""
    except TaskError as exc:  # a record's bound: the MFP is asked again
        return None, str(exc)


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
        default = None if q.default is None else str(q.default)  # Enter: what the task's policy would take
        return int(_Asker(input_fn, print_fn).ask(prompt, _int_in(0, len(q.alternatives) - 1), default))

    return choose
