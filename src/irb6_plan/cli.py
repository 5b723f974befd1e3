"""The command line: ``irb6-plan plan | servo | study | dialog | view | plot | demo | bench |
examples | init | ik | fk``.

Exit statuses: 0 ok; 2 bad input of any kind, or a task that cannot be planned (one line on
stderr naming the file, the key and the value; nothing is written); 3 ``plan --strict`` refused
a plan that is not executable as it stands (nothing is written); 4 the operating system refused
an output (disk full, read-only folder, permission; the message names the user's path, checked
before any work where it can be); 130 interrupted (SIGINT, SIGTERM, SIGHUP, SIGQUIT; nothing
is written, no temporary file is left); 1 an internal error (a bug: please report it). Stopping
the live viewer with Ctrl-C is not an error (0). Heavy modules (numpy, Pinocchio, toppra) load
only inside :func:`main`, after the signal handlers, so that Ctrl-C during start-up is an
interruption too (before :func:`main`, :mod:`irb6_plan.__main__` guards the process's start).
Importing this module changes nothing in the process: :func:`main` installs its handlers for
its run and restores them after it.

This module declares the options of every command and handles what every run shares (the
signals, the exit statuses, the output streams); each command's work is its module's ``run``
in :mod:`irb6_plan.commands` (:data:`COMMANDS`).
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import warnings
from importlib import import_module

from . import __version__, _native
from .commands import TOOL_FORM, err
from .errors import (
    ERROR_PREFIX,
    EXIT_BAD_INPUT,
    EXIT_INTERNAL,
    EXIT_INTERRUPTED,
    EXIT_OS_ERROR,
    EXIT_STRICT,
    INTERRUPTED,
    STOP_SIGNAL_NAMES,
    PlanError,
    Terminated,
    escape,
    printable,
)
from .limit_quantities import PERIOD_BOUNDS_S

__all__ = ["EXIT_BAD_INPUT", "EXIT_INTERNAL", "EXIT_INTERRUPTED", "EXIT_OS_ERROR", "EXIT_STRICT", "main"]

STOP_SIGNALS = tuple(getattr(signal, n) for n in STOP_SIGNAL_NAMES if hasattr(signal, n))
"""The termination signals a shell or a supervisor sends; each ends a run cleanly (exit 130)."""
COMMANDS = {"plan": "commands.plan", "servo": "commands.servo", "study": "commands.study",
            "dialog": "commands.dialog", "demo": "commands.demo", "view": "commands.view",
            "plot": "commands.plot", "bench": "commands.bench", "examples": "commands.examples",
            "init": "commands.init", "ik": "commands.ik", "fk": "commands.fk"}
"""Each command's module (in :mod:`irb6_plan.commands`, with its ``run(args)``): imported only
when that command runs, so that ``--help`` and each command load only what they use."""


def _die(msg: str, code: int = EXIT_BAD_INPUT) -> int:
    err(f"{ERROR_PREFIX}{msg}")
    return code


_stopping: list[int] = []


def _on_signal(signum, frame):  # pragma: no cover - exercised by subprocess tests
    if _stopping:  # already stopping: let the clean-up (temporary files) finish
        return
    _stopping.append(signum)
    exc = KeyboardInterrupt() if signum == signal.SIGINT else Terminated(signum)
    # the writers' module may be half imported when the signal comes: no defer_signal yet, and
    # no writer holding the signals either
    defer = getattr(sys.modules.get("irb6_plan.trajectory_io"), "defer_signal", None)
    if defer is not None and defer(exc):  # a writer's renames: acted on after them
        return
    raise exc


def _ignore_stop_signals() -> None:
    """An interrupted command line ends with 130 whatever signals follow: they are ignored until
    the process has exited (Python's finalization restores the default action of a handled
    signal, under which a second SIGTERM in its last milliseconds would end it with 143; an
    ignored one it leaves ignored). Only for the command line's own process
    (:func:`command_line`), never for a program that calls :func:`main`."""
    for sig in STOP_SIGNALS:
        try:
            signal.signal(sig, signal.SIG_IGN)
        except (ValueError, OSError):  # pragma: no cover - not the main thread
            pass


_MEMORY_ADVICE = {
    None: "not enough memory while planning this task (raise DP, DF, DFW or dT, or split the task)",
    "study": "not enough memory for the study grid (give fewer grid points, or split the grid over several runs)",
    "bench": "not enough memory for the benchmarks (run them with --quick, or on a larger machine)",
    "view": "not enough memory to show this (a trajectory of fewer fulcrums, or --no-animation)",
}
"""What a MemoryError that nothing caught before says, by command (the readers name their file)."""

_ROBOT_CHOICES = ("irb6", "irp6p")
"""``--robot``'s values: the names of :data:`irb6_plan.params.ROBOTS`, written again here (a test
keeps them equal) because importing params loads numpy: 210-260 ms against the parser's 35-60 ms
(``python -X importtime``, 2026-12-18), which ``--help`` and a bad argument would pay."""
_ROBOT_HELP = ("the arm: irb6 (the paper's IRb-6) or irp6p (the IRp-6 as WUT's MRROC++ models it); a task "
               "without [robot] takes it, a task, trajectory or setpoint file for the other arm is an error "
               "(default: the file's)")
_ARM_HELP = "the arm: irb6 (the paper's IRb-6, the default) or irp6p (the IRp-6 as WUT's MRROC++ models it)"


def _add_tool(parser, where: str = "") -> None:
    """``--tool``, the same for every command that takes it (:data:`irb6_plan.commands.TOOL_FORM`)."""
    parser.add_argument("--tool", metavar=TOOL_FORM, help=f"the tool, l6 and lambda6 [m], e.g. 0,0.16 or 0 0.16 "
                        f"(default: the flange, 0,0){where}")


class _UsageError(Exception):
    """A command line argparse refuses (an unknown option, a bad choice, a missing argument)."""


class _Parser(argparse.ArgumentParser):
    """argparse with its errors as one line (the README's promise for bad input): the message
    and where to read the usage, instead of the usage and the message on two or more lines."""

    def error(self, message: str):  # type: ignore[override]
        where = f"{self.prog}: " if " " in self.prog else ""  # a command's name; the program's is the prefix already
        raise _UsageError(f"{where}{message} (see {self.prog} --help)")


class _Version(argparse.Action):
    """``--version``: the version, then the optional C speedups in use (looked up only when
    asked, so that other runs do not load them for it)."""

    def __init__(self, option_strings, dest, version: str, **kwargs):
        super().__init__(option_strings, dest, default=argparse.SUPPRESS, **kwargs)
        self.version = version

    def __call__(self, parser, namespace, values, option_string=None):
        built = [name for name, used in _native.status().items() if used]
        why = "off (IRB6_PLAN_PURE_PYTHON)" if _native.PURE_PYTHON else ", ".join(built) or "none built"
        sys.stdout.write(f"{self.version}\nC speedups: {why}\n")
        parser.exit()


def _add_plan(sub) -> None:
    pp = sub.add_parser("plan", help="plan a task file and write the trajectory")
    pp.add_argument("task", help="task file (TOML)")
    pp.add_argument("-o", "--output", required=True, help="output file: .csv, .json or .npz")
    pp.add_argument("-q", "--quiet", action="store_true", help="print nothing but errors")
    pp.add_argument("--strict", action="store_true",
                    help="exit 3 and write nothing if `servo --timing task` would stretch an MFP's time "
                         "(the ramps from and to rest counted), a fulcrum was corrected, or the orientation "
                         "error exceeds DF")
    pp.add_argument("--robot", choices=_ROBOT_CHOICES, default=None, help=_ROBOT_HELP)

def _add_servo(sub) -> None:
    ps = sub.add_parser("servo", help="plan a task, then write setpoints at the servo period within the limits")
    ps.add_argument("task", help="task file (TOML)")
    ps.add_argument("-o", "--output", required=True, help="setpoints: .csv, .json (ROS 2 JointTrajectory) or .mcap "
                    "(a ROS 2 bag; the `ros` extra)")
    ps.add_argument("--period", type=float, default=None,
                    help=f"servo period [s], within [{PERIOD_BOUNDS_S[0]:g}, {PERIOD_BOUNDS_S[1]:g}] (default: the "
                         "task's [limits] period_s, else 0.002)")
    ps.add_argument("--timing", choices=("task", "fastest"), default="task",
                    help="task: keep each MFP's time where the motors can, stretch the rest; "
                         "fastest: time-optimal under the limits")
    ps.add_argument("-q", "--quiet", action="store_true", help="print nothing but errors")
    ps.add_argument("--robot", choices=_ROBOT_CHOICES, default=None, help=_ROBOT_HELP)

def _add_study(sub) -> None:
    pt = sub.add_parser("study", help="the placement study: the task's workpiece frame at every grid point, planned")
    pt.add_argument("task", help="task file (TOML)")
    pt.add_argument("--x", required=True, metavar="A:B:N", help="x of the workpiece frame [m]: N values from A to B")
    pt.add_argument("--y", required=True, metavar="A:B:N", help="y of the workpiece frame [m]")
    pt.add_argument("--z", metavar="A:B:N", help="z [m] (default: the task frame's)")
    pt.add_argument("--yaw", metavar="A:B:N", help="yaw about z0 [deg] (default: the task frame's)")
    pt.add_argument("-o", "--output", required=True, help="the study table: .csv")
    pt.add_argument("--plot", help="map of feasibility and a figure over x, y: .png, .pdf or .svg")
    pt.add_argument("--figure", help="what --plot maps beside feasibility: min_clearance_m (default), min_sigma, "
                    "fulcrums, corrections, collisions, cycle_s (with --cycle)")
    pt.add_argument("--cycle", action="store_true", help="add cycle_s: the `servo --timing fastest` duration [s] of "
                    "each feasible placement, and name the shortest")
    pt.add_argument("--workers", type=int, help="run on a Dask LocalCluster of N processes")
    pt.add_argument("--scheduler", help="run on the Dask cluster whose scheduler is at ADDRESS")
    pt.add_argument("-q", "--quiet", action="store_true", help="print nothing but errors")
    pt.add_argument("--robot", choices=_ROBOT_CHOICES, default=None, help=_ROBOT_HELP)

def _add_dialog(sub) -> None:
    pd = sub.add_parser("dialog", help="the paper's question sequence; writes the task file and plans it")
    pd.add_argument("-o", "--output", default="dialog.csv", help="trajectory output (.csv, .json, .npz)")
    pd.add_argument("--task-out", default="dialog_task.toml", help="where to write the task file")
    pd.add_argument("-q", "--quiet", action="store_true")
    pd.add_argument("--robot", choices=_ROBOT_CHOICES, default=None,
                    help="the arm the task is for: irb6 (the paper's IRb-6, default) or irp6p (the IRp-6 as "
                         "MRROC++ models it); the task file written then has [robot] model = \"irp6p\"")

def _add_demo(sub) -> None:
    pm = sub.add_parser("demo", help="print the home pose and an IK round trip")
    pm.add_argument("--robot", choices=_ROBOT_CHOICES, default=None,
                    help="the arm: irb6 (the paper's IRb-6, default) or irp6p (the IRp-6 as MRROC++ models it)")

def _add_view(sub) -> None:
    pv = sub.add_parser("view", help="meshcat scene of a trajectory (.csv), a task (.toml) or one pose")
    pv.add_argument("source", nargs="?", help="a task (.toml), a trajectory (.csv, .json or .npz of irb6-plan plan) "
                    "or a setpoint CSV of irb6-plan servo (with its sidecar)")
    pv.add_argument("--pose", help="show one pose: five link angles in degrees, 'th1,th2,th3,th4,th5' or "
                    "th1 th2 th3 th4 th5")
    _add_tool(pv, "; for --pose without a file")
    pv.add_argument("--html", help="write the scene (animation included) to one offline HTML file")
    pv.add_argument("--dp", type=float, help="tube diameter DP [m] for setpoints (default: their task's)")
    pv.add_argument("--no-animation", action="store_true", help="static scene")
    pv.add_argument("--seconds", type=float, help="live mode: serve this long, then stop")
    pv.add_argument("--robot", choices=_ROBOT_CHOICES, default=None, help=_ROBOT_HELP)

def _add_plot(sub) -> None:
    pl = sub.add_parser("plot", help="the paper's Figures 7a, 7b, 8, tube and singularity panels; or a setpoint "
                        "CSV's speeds, accelerations and jerks against the limits")
    pl.add_argument("source", help="a task (.toml), a trajectory (.csv, .json or .npz of irb6-plan plan) or a "
                    "setpoint CSV of irb6-plan servo (with its sidecar: speeds, accelerations and jerks)")
    pl.add_argument("-o", "--output", required=True, help="figure file: .png, .pdf or .svg")
    pl.add_argument("--dp", type=float, help="tube diameter DP [m] drawn (default: the file's task's)")
    pl.add_argument("--task", help="for a setpoint CSV: the task whose [limits] to draw (default: its own)")
    pl.add_argument("-q", "--quiet", action="store_true")
    pl.add_argument("--robot", choices=_ROBOT_CHOICES, default=None, help=_ROBOT_HELP)

def _add_examples(sub) -> None:
    pe = sub.add_parser("examples", help="list the task files the package ships, or copy one (or all) here")
    pe.add_argument("name", nargs="?", help="the example to copy (its name without .toml), or 'all'")
    pe.add_argument("-o", "--output", metavar="DIR", help="the folder to copy into (default: the current folder)")
    pe.add_argument("--force", action="store_true", help="overwrite a file that exists (else exit 2)")


def _add_init(sub) -> None:
    pi = sub.add_parser("init", help="write a commented template task that plans as written")
    pi.add_argument("task", metavar="TASK.toml", help="the task file to write")
    pi.add_argument("--force", action="store_true", help="overwrite a file that exists (else exit 2)")


def _add_ik(sub) -> None:
    pk = sub.add_parser("ik", help="every closed-form branch of a tool pose (m, deg): link, actuator (and motor) "
                        "coordinates, which are valid and why the others are not", epilog="The pose as one "
                        "word: ik 0.5,0,1,auto,90,0")
    for name in ("x", "y", "z"):  # one argument each: argparse cannot print a tuple metavar in its errors
        pk.add_argument(name, metavar=name.upper(), help=f"the tool point's {name} [m]")
    pk.add_argument("phi", metavar="PHI", help="ZYZ Euler angle Φ [deg], or auto (the Φ the 5-axis arm can reach)")
    pk.add_argument("theta", metavar="THETA", help="ZYZ Euler angle Θ [deg]")
    pk.add_argument("psi", metavar="PSI", help="ZYZ Euler angle Ψ [deg]")
    _add_tool(pk)
    pk.add_argument("--tol", metavar="M", help="the constraint residual accepted [m] (default 1e-6)")
    pk.add_argument("--json", action="store_true", help="print one JSON object (for scripts)")
    pk.add_argument("--robot", choices=_ROBOT_CHOICES, default=None, help=_ARM_HELP)


def _add_fk(sub) -> None:
    pf = sub.add_parser("fk", help="the tool pose (m, deg) and the actuator (and motor) coordinates of link "
                        "coordinates [deg]", epilog="The angles as one word: fk -10,-90,0,0,0")
    for k in range(1, 6):  # one argument each: argparse cannot print a tuple metavar in its errors
        pf.add_argument(f"th{k}", metavar=f"TH{k}", help=f"link coordinate Θ'{k} [deg]")
    _add_tool(pf)
    pf.add_argument("--json", action="store_true", help="print one JSON object (for scripts)")
    pf.add_argument("--robot", choices=_ROBOT_CHOICES, default=None, help=_ARM_HELP)


def _add_bench(sub) -> None:
    pb = sub.add_parser("bench", help="run the benchmarks and print the table")
    pb.add_argument("--quick", action="store_true", help="small sizes")
    pb.add_argument("--json", default=None, help="also write the results to this JSON file")
    peers = pb.add_mutually_exclusive_group()
    peers.add_argument("--peers", metavar="DIR", default=None,
                       help="the folder of peers.py, the other libraries' benchmarks (default: the repository's)")
    peers.add_argument("--no-peers", action="store_true", help="leave the other libraries out")


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="irb6-plan", description="PLAN2 reference trajectories for the ASEA IRb-6 and the IRp-6 "
                "(as WUT's MRROC++ controller models it).")
    p.add_argument("--version", action=_Version, nargs=0, version=f"irb6-plan {__version__}",
                   help="show the version and which optional C speedups are in use, and exit")
    sub = p.add_subparsers(dest="command", required=True)
    for add in (_add_plan, _add_servo, _add_study, _add_dialog, _add_demo, _add_view, _add_plot,
                _add_examples, _add_init, _add_ik, _add_fk, _add_bench):
        add(sub)
    p.commands = sub.choices  # each command's parser, for the words it does not take
    return p


def _parse(argv: list[str]) -> argparse.Namespace:
    """The command line parsed; words no option or argument takes are refused by the command's
    own parser (``irb6-plan fk: unrecognized arguments: ... (see irb6-plan fk --help)``)."""
    parser = build_parser()
    args, extra = parser.parse_known_args(_split_coordinates(argv, parser))
    if extra:
        parser.commands[args.command].error(f"unrecognized arguments: {' '.join(extra)}")
    return args


_JOINED_OPTIONS = {"--pose": 5, "--x": 1, "--y": 1, "--z": 1, "--yaw": 1, "--tool": 2}
"""The options whose value is one word that may start with '-' (a negative angle or length), with
how many comma-separated numbers it holds: ``--pose`` five angles, ``--tool`` two lengths (each
may also be given as that many words)."""


def _join_option_values(argv: list[str]) -> list[str]:
    """``--pose -10,-90,0,0,0`` as ``--pose=-10,-90,0,0,0``: argparse takes a value that starts
    with '-' for an option, and half the working space has a negative Θ'1. A value given as
    several numbers (``--tool L6 LAMBDA6``, ``--pose -10 -90 0 0 0``, ``--tool 0.05, 0.16``) is
    joined with commas up to the option's count (:data:`_JOINED_OPTIONS`), the one form it is
    parsed from (:data:`irb6_plan.commands.TOOL_FORM`)."""
    out, k = [], 0
    while k < len(argv):
        a = argv[k]
        if a not in _JOINED_OPTIONS or k + 1 == len(argv):
            out.append(a)
            k += 1
            continue
        value, k = argv[k + 1], k + 2
        while (len([w for w in value.split(",") if w.strip()]) < _JOINED_OPTIONS[a] and k < len(argv)
               and _is_number(argv[k].rstrip(","))):
            value, k = f"{value.rstrip(',')},{argv[k]}", k + 1
        out.append(f"{a}={value}")
    return out


_COORDINATE_COMMANDS = ("fk", "ik")
"""The commands whose coordinates may also be given as one comma-separated word, as ``--pose``
takes them (``fk -10,-90,0,0,0``, ``ik 0.5,0,1,auto,90,0``), and may start with '-' in any form
a number takes (``fk -1e-3 -90 0 0 0``)."""


def _split_coordinates(argv: list[str], parser: argparse.ArgumentParser) -> list[str]:
    """``fk`` and ``ik`` (:data:`_COORDINATE_COMMANDS`): their options as given, then ``--`` and
    their coordinates, a comma-separated word split into its fields (each stripped; a word's
    trailing comma separates it from the next coordinate word, as in ``30, -70, ...``), so that
    argparse takes a coordinate such as ``-1e-3`` for a value and not for an option. An empty
    field stays an empty coordinate, which the command refuses by its name (``TH2 '': not a
    number``, as ``view --pose`` does). The words of any other command are returned as given.
    Runs after :func:`_join_option_values`."""
    command = next((k for k, a in enumerate(argv) if not a.startswith("-")), None)
    if command is None or argv[command] not in _COORDINATE_COMMANDS:
        return argv
    sub = parser.commands[argv[command]]
    options, words, k = [], [], command + 1
    while k < len(argv):  # the options and their values first, so that a value is no coordinate
        a = argv[k]
        if a == "--":
            words += argv[k + 1:]
            break
        value = _takes_value(sub, a)
        if value is None:  # a coordinate, or a stray word the command refuses
            words.append(a)
        else:
            options.append(a)
            if value and k + 1 < len(argv):  # its value, as given
                k += 1
                options.append(argv[k])
        k += 1
    coordinates = []
    for i, a in enumerate(words):
        fields = [w.strip() for w in a.split(",")]
        if len(fields) > 1 and fields[-1] == "" and i + 1 < len(words):
            fields.pop()
        coordinates += fields
    joined = len(coordinates) > len(words)
    names = [a.metavar for a in sub._actions if not a.option_strings]  # the command's coordinates, in order
    if joined and len(coordinates) != len(names):  # a comma word: say what it gave, not argparse's leftovers
        sub.error(f"{','.join(coordinates)!r}: {len(coordinates)} coordinates; give the {len(names)} "
                  f"{' '.join(names)}, as words or as one word with commas")
    return [*argv[:command + 1], *options, "--", *coordinates]


def _takes_value(sub: argparse.ArgumentParser, word: str) -> bool | None:
    """Whether the option of ``sub`` that ``word`` names (``--opt``, ``--opt=value`` or a unique
    abbreviation, as argparse reads them) takes the next word for its value; None where ``word``
    is not an option (a number such as -1e-3 is not). An unknown option takes none: the
    command refuses it by name."""
    if not word.startswith("-") or _is_number(word.split(",")[0]):
        return None
    name = word.split("=", 1)[0]
    actions = sub._option_string_actions  # argparse's own table of the command's options
    near = [o for o in actions if o == name] or [o for o in actions if o.startswith(name) and name.startswith("--")]
    return len(near) == 1 and actions[near[0]].nargs is None and "=" not in word


def _is_number(word: str) -> bool:
    try:
        float(word)
    except ValueError:
        return False
    return True


def _streams() -> None:
    """Standard streams that cannot fail on a character: a summary with Θ on an ASCII stdout
    (PYTHONIOENCODING=ascii, LANG=C) shows \\u0398 instead of raising."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.reconfigure(errors="backslashreplace")
        except (AttributeError, ValueError, OSError):
            pass


class _Escaping:
    """Standard output for a run: every character that is not printable but a newline or a tab
    (ESC, OSC, U+202E, ...) is written escaped as repr writes it, so that text from a file (a
    task's path, an obstacle's name) cannot drive the terminal. Anything else is the stream's."""

    def __init__(self, stream) -> None:
        self._stream = stream

    def write(self, text: str) -> int:
        self._stream.write(printable(text, keep="\n\t"))
        return len(text)

    def __getattr__(self, name: str):
        return getattr(self._stream, name)


def main(argv: list[str] | None = None) -> int:
    """Run the command line on ``argv`` (default ``sys.argv[1:]``); returns the exit status (see
    the module's docstring). The termination signals are handled for the run and restored after it."""
    return _run(argv, process=False)


def command_line() -> int:
    """The command line on ``sys.argv`` as this process's whole work (:mod:`irb6_plan.__main__`):
    :func:`main`, except that after an interruption the termination signals stay ignored until
    the process has exited, so that it ends with 130 whatever follows."""
    return _run(None, process=True)


def _run(argv: list[str] | None, process: bool) -> int:
    _stopping.clear()
    stdout = sys.stdout
    previous = {}
    command = None
    try:
        for sig in STOP_SIGNALS:
            if signal.getsignal(sig) is not signal.SIG_IGN:  # nohup, a background job: stay ignored
                previous[sig] = signal.signal(sig, _on_signal)
    except ValueError:  # not the main thread: leave the signals alone
        previous = {}
    try:
        _streams()
        if sys.stdout is not None:
            sys.stdout = _Escaping(sys.stdout)
        warnings.filterwarnings("ignore", category=RuntimeWarning)  # numpy's: the error says it better
        args = _parse(_join_option_values(sys.argv[1:] if argv is None else list(argv)))
        command = args.command
        return import_module(f".{COMMANDS[args.command]}", __package__).run(args)
    except PlanError as exc:
        return _die(escape(exc, 12000))
    except _UsageError as exc:
        return _die(escape(exc, 4096))
    except (KeyboardInterrupt, Terminated):
        return _die(INTERRUPTED, EXIT_INTERRUPTED)
    except EOFError:
        return _die("input ended before the dialog was complete; nothing was written")
    except OSError as exc:
        if isinstance(exc, BrokenPipeError) and not exc.filename:
            # stdout closed by its reader (``| head``): stop quietly, as careful tools do
            try:
                sys.stdout = open(os.devnull, "w")  # so that the flush at exit cannot fail again
            except OSError:
                pass
            return EXIT_OS_ERROR
        where = escape(exc.filename, 4096) if exc.filename else "standard output or error"
        return _die(f"{where}: {exc.strerror or escape(exc, 200)}", EXIT_OS_ERROR)
    except MemoryError:  # the readers and the planner's estimates say more, where they know it
        return _die(_MEMORY_ADVICE.get(command, _MEMORY_ADVICE[None]))
    except RecursionError:
        return _die("input nested too deeply")
    except Exception as exc:  # a bug: still one line, no traceback
        if _stopping:  # a signal's Terminated, turned by an import it broke into another error (numpy's ImportError)
            return _die(INTERRUPTED, EXIT_INTERRUPTED)
        return _die(f"internal error ({type(exc).__name__}: {escape(exc, 200)}); please report it", EXIT_INTERNAL)
    finally:
        if isinstance(sys.stdout, _Escaping):
            sys.stdout = stdout
        if process and _stopping:
            _ignore_stop_signals()  # not the handlers before the run: the run is over
        else:
            for sig, handler in previous.items():
                try:
                    signal.signal(sig, handler)
                except (ValueError, TypeError):
                    pass


if __name__ == "__main__":  # pragma: no cover - ``python -m irb6_plan.cli``, as ``python -m irb6_plan``
    sys.exit(command_line())
