"""The command line: ``irb6-plan plan | dialog | demo | bench``.

Bad input of any kind ends with one line on stderr naming the file, the key and the value,
and exit status 2; nothing is written. Heavy modules (Pinocchio) load only in the commands
that use them.
"""

from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path

from .errors import PlanError

__all__ = ["main"]

EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130
OUTPUT_SUFFIXES = (".csv", ".json", ".npz")


def _die(msg: str, code: int = EXIT_BAD_INPUT) -> int:
    print(f"irb6-plan: error: {msg}", file=sys.stderr)
    return code


class _Terminated(Exception):
    pass


def _on_sigterm(signum, frame):  # pragma: no cover - exercised by a subprocess test
    raise _Terminated()


def _check_output(path: str) -> Path:
    p = Path(path)
    if p.suffix.lower() not in OUTPUT_SUFFIXES:
        raise PlanError(f"output {path}: unknown format {p.suffix!r}; use .csv, .json or .npz")
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise PlanError(f"output {path}: folder {str(parent)!r} does not exist")
    return p


def _progress_bar(quiet: bool):
    if quiet:
        return None, None
    from tqdm import tqdm

    bar = {"t": None}

    def progress(done: int, total: int) -> None:
        if bar["t"] is None:
            bar["t"] = tqdm(total=total, unit="segment", file=sys.stderr, leave=False,
                            disable=None, mininterval=0.5)
        bar["t"].update(1)

    def close() -> None:
        if bar["t"] is not None:
            bar["t"].close()

    return progress, close


def _run_plan(task, output: Path | None, quiet: bool, chooser=None) -> int:
    from .plan2 import plan
    from .trajectory import format_summary

    progress, close = _progress_bar(quiet)
    try:
        traj = plan(task, chooser=chooser, progress=progress)
    finally:
        if close:
            close()
    if output is not None:
        traj.write(output)
    if not quiet:
        print(format_summary(traj.summary))
        if output is not None:
            print(f"wrote {output} ({len(traj)} fulcrums)")
    return 0


def cmd_plan(args) -> int:
    from .task import load_task

    out = _check_output(args.output)
    task = load_task(args.task)
    return _run_plan(task, out, args.quiet)


def cmd_demo(args) -> int:
    import numpy as np

    from . import forward_kinematics, inverse_kinematics, to_actuators
    from .params import HOME_LINK_DEG
    from .pinocchio_model import IRb6Pinocchio

    home = np.deg2rad(HOME_LINK_DEG)
    T = forward_kinematics(home)
    print("home pose Θ' =", HOME_LINK_DEG, "deg")
    print("flange position [m]:", np.round(T[:3, 3], 9), " roll axis:", np.round(T[:3, 2], 9))
    th = np.deg2rad([30.0, -70.0, 15.0, -40.0, 100.0])
    ik = inverse_kinematics(forward_kinematics(th))
    print("IK round trip of Θ' = [30, -70, 15, -40, 100] deg ->", np.round(np.rad2deg(ik.theta), 9),
          f"(valid: {bool(ik.valid)}, {int(ik.n_valid)} admissible solution(s))")
    print("actuators Θa [deg]:", np.round(np.rad2deg(to_actuators(th)), 6))
    v = IRb6Pinocchio().verify(th, forward_kinematics(th))
    print(f"Pinocchio check: {v.max_position_error_m:.1e} m, {v.max_orientation_error_rad:.1e} rad")
    return 0


def cmd_dialog(args) -> int:
    from .dialog import run_dialog

    out = _check_output(args.output)
    task, text = run_dialog(input_fn=input, print_fn=print)
    tpath = Path(args.task_out)
    from .trajectory import atomic_write_text

    atomic_write_text(tpath, text)
    print(f"wrote task file {tpath}")
    from .dialog import ask_chooser

    return _run_plan(task, out, args.quiet, chooser=ask_chooser(input, print))


def cmd_bench(args) -> int:
    from .bench import main as bench_main

    return bench_main((["--quick"] if args.quick else []) + (["--json", args.json] if args.json else []))


def build_parser() -> argparse.ArgumentParser:
    from . import __version__

    p = argparse.ArgumentParser(prog="irb6-plan", description="PLAN2 reference trajectories for the ASEA IRb-6.")
    p.add_argument("--version", action="version", version=f"irb6-plan {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    pp = sub.add_parser("plan", help="plan a task file and write the trajectory")
    pp.add_argument("task", help="task file (TOML)")
    pp.add_argument("-o", "--output", required=True, help="output file: .csv, .json or .npz")
    pp.add_argument("-q", "--quiet", action="store_true", help="print nothing but errors")
    pp.set_defaults(func=cmd_plan)
    pd = sub.add_parser("dialog", help="the paper's question sequence; writes the task file and plans it")
    pd.add_argument("-o", "--output", default="dialog.csv", help="trajectory output (.csv, .json, .npz)")
    pd.add_argument("--task-out", default="dialog_task.toml", help="where to write the task file")
    pd.add_argument("-q", "--quiet", action="store_true")
    pd.set_defaults(func=cmd_dialog)
    pm = sub.add_parser("demo", help="print the home pose and an IK round trip")
    pm.set_defaults(func=cmd_demo)
    pb = sub.add_parser("bench", help="run the benchmarks and print the table")
    pb.add_argument("--quick", action="store_true", help="small sizes")
    pb.add_argument("--json", default=None, help="also write the results to this JSON file")
    pb.set_defaults(func=cmd_bench)
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    previous = signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        return args.func(args)
    except PlanError as exc:
        return _die(str(exc))
    except (KeyboardInterrupt, _Terminated):
        return _die("interrupted; no output file was written", EXIT_INTERRUPTED)
    except EOFError:
        return _die("input ended before the dialog was complete; nothing was written")
    except OSError as exc:
        return _die(f"{exc.filename or ''}: {exc.strerror or exc}")
    finally:
        signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
