"""What several commands share: planning a task with a progress bar, ``--robot``, reading what
``view`` and ``plot`` show, ``--pose`` and ``--tool``."""

from __future__ import annotations

import contextlib
import math
import sys
from pathlib import Path

import numpy as np

from ..errors import PlanError, TaskError, escape, show_value
from ..kinematics import FLANGE, Tool
from ..kinematics.forward import tool_length_slip
from ..params import IRB6, ROBOTS, planned_robot
from ..plan2 import plan
from ..setpoints import SETPOINT_COLUMNS, Setpoints, is_setpoint_table
from ..setpoints_io import missing_sidecar, read_setpoints
from ..task import TOOL_KEYS
from ..task_io import load_task, with_robot
from ..trajectory_columns import COLUMNS, EXTRA_COLUMNS
from ..trajectory_io import (
    SETPOINTS_FORMAT,
    MetaKey,
    check_table,
    meta_path,
    read_csv,
    read_sidecar,
    read_trajectory,
    sidecar_fits,
    write_trajectory,
)
from . import TOOL_FORM, err

STAGE_WORDS = {"resolve_mfps": "the main fulcrums", "main_fulcrums": "planning", "check_corrections": "corrections",
               "window_alternative": "the other window policy", "insert_aifps": "adding AIFPs",
               "check_collisions": "clearances", "verify_table": "checking (Pinocchio)", "feasibility": "motor limits",
               "build_summary": "summary", "write": "writing the file"}
"""What the progress bar says while each stage of :data:`irb6_plan.plan2.generate.STAGES` runs, and
``write`` while ``plan`` writes its output: after the last segment the check and the file can
take as long again, and the bar says which."""


def progress_bar(quiet: bool, early: bool = True):
    """A tqdm bar on stderr for the planner's segments, the stage it is in (:data:`STAGE_WORDS`,
    through ``plan``'s ``stage_hook``), and its closer; (None, None, None) when quiet or when
    stderr cannot show it. ``early``: drawn from the first stage; else from the first segment
    done (a dialog's questions in the first segment are asked with no bar drawn beside them)."""
    stream = sys.stderr
    if quiet or stream is None:
        return None, None, None
    try:
        if not stream.writable():
            return None, None, None
    except (OSError, ValueError, AttributeError):
        return None, None, None
    from tqdm import tqdm  # 58-150 ms to import: only a run that shows its progress bar needs it

    bar = {"t": None, "broken": False, "stage": ""}

    def shown(call) -> None:
        if bar["broken"]:
            return
        try:
            call()
        except (OSError, ValueError):  # stderr closed or broken: plan on without the bar
            bar["broken"] = True

    def start(total: int | None) -> None:
        if bar["t"] is None:  # from the first stage: the bar's clock is the run's
            bar["t"] = tqdm(total=total, unit="segment", file=stream, leave=False, disable=None,
                            mininterval=0.5, desc=bar["stage"])

    def progress(done: int, total: int) -> None:
        def update():
            start(total)
            if bar["t"].total is None:  # the segments' count, known from the first one done
                bar["t"].total = total
            bar["t"].update(1)
        shown(update)

    @contextlib.contextmanager
    def stage(name: str):
        bar["stage"] = STAGE_WORDS.get(name, name)
        if early or bar["t"] is not None:
            shown(lambda: (start(None), bar["t"].set_description(bar["stage"])))  # set_description redraws it
        yield

    def close() -> None:
        if bar["t"] is not None:
            try:
                bar["t"].close()
            except (OSError, ValueError):
                pass

    return progress, stage, close


def plan_task(task, quiet: bool, chooser=None, bar=None):
    """:func:`irb6_plan.plan2.plan` with the progress bar (unless ``quiet``): a new one, closed
    when the plan is done, or ``bar`` (the three of :func:`progress_bar`), left open."""
    progress, stage, close = bar or progress_bar(quiet, early=chooser is None)
    try:
        return plan(task, chooser=chooser, progress=progress, stage_hook=stage)
    finally:
        if close and bar is None:
            close()


def write_trajectory_noting(traj, output: Path) -> None:
    """Write the trajectory; say so where a CSV's name leaves no room for its sidecar."""
    write_trajectory(traj, output)
    if output.suffix.lower() == ".csv" and not sidecar_fits(output):
        err(f"note: {escape(output.name, 80)} leaves no room in a file name for its metadata sidecar; "
            "view and plot will need --dp (or write .json or .npz)")


def robot_option(name: str | None, task=None, task_path: str | None = None, traj=None, source: str | None = None,
                 planned: bool = False):
    """``--robot`` applied to a task or a trajectory by the library's rules: a task file's by
    :func:`irb6_plan.task_io.with_robot`, a file made for an arm's (a trajectory; ``planned``:
    ``task`` is the one a file was made from, a setpoint sidecar's) by
    :func:`irb6_plan.params.planned_robot`; a conflict names the file (``task_path``, else
    ``source``). Returns the task (or None) with the robot set, and the robot."""
    if task is None and traj is not None:
        task = traj.task
    planned = planned or traj is not None
    if name is None:
        return task, getattr(task, "robot", IRB6)
    robot = ROBOTS[name]
    if task is None:
        return None, robot
    if not planned:  # a task file: the rule of load_task(path, robot=)
        toml = task_path is not None and str(task_path).lower().endswith(".toml")
        return with_robot(task, robot, named=None if toml else True, option="--robot",
                          where=task_path if task_path is not None else source), robot
    return task, planned_robot(task.robot, robot, where=source or task.source, option="--robot")


def load_for_face(source: str, dp: float | None, robot: str | None = None):
    """What ``view`` and ``plot`` show, read once: a task file planned now or a trajectory
    file (a :class:`~irb6_plan.trajectory.Trajectory`), or a setpoint CSV of ``servo`` (a
    :class:`~irb6_plan.setpoints.Setpoints`). The arm, the tool and DP are the object's (its
    task's); a task without ``[robot]`` takes ``--robot``, and a ``--robot`` that contradicts the
    file is a PlanError naming it. A CSV without its sidecar is refused: the tool is never guessed."""
    if dp is not None and not (math.isfinite(dp) and dp > 0):
        raise PlanError(f"--dp {dp!r}: the tube diameter must be a finite number > 0 [m]")
    p = Path(source)
    suffix = p.suffix.lower()
    if suffix == ".toml":
        task, _ = robot_option(robot, load_task(p), str(p))
        return plan(task)
    if suffix in (".csv", ".json", ".npz"):
        if not p.is_file():
            raise PlanError(f"{escape(source, 4096)}: no such file")
        side = _sidecar(meta_path(p)) if suffix == ".csv" else None
        if isinstance(side, dict) and side.get(MetaKey.FORMAT) == SETPOINTS_FORMAT:  # setpoints of `servo`
            sp = read_setpoints(p, meta=side)
            robot_option(robot, task=sp.task, planned=True, source=source)  # a conflict is an error
            return sp
        if suffix != ".csv" or meta_path(p).exists():
            traj = read_trajectory(p, meta=side if isinstance(side, dict) else None)  # the sidecar read once
            robot_option(robot, traj=traj, source=source)  # a conflict is an error
            return traj
        _refuse_without_sidecar(p)
    raise PlanError(f"{source}: give a task file (.toml) or a trajectory (.csv, .json, .npz)")


def _refuse_without_sidecar(p: Path) -> None:
    """A CSV without its sidecar: a damaged file says what is wrong with it; a sound one is
    refused, naming the missing sidecar and what to do (its tool and arm are not in the rows)."""
    try:
        cols = read_csv(p)
        setpoints = is_setpoint_table(cols)
        if setpoints:
            check_table(cols, SETPOINT_COLUMNS, "a setpoint CSV")
        else:
            check_table(cols, COLUMNS + EXTRA_COLUMNS, "a trajectory CSV")
    except (ValueError, IndexError, KeyError) as exc:
        raise PlanError(f"{escape(p, 4096)}: not a trajectory CSV written by irb6-plan ({escape(exc, 200)})") from None
    raise PlanError(missing_sidecar(p, setpoints=setpoints))


def _sidecar(side: Path):
    """A CSV's sidecar, parsed (a plan's trajectory or servo setpoints name their ``format``),
    or None if there is none or it is not JSON."""
    try:
        return read_sidecar(side)
    except (OSError, ValueError):
        return None


def is_setpoints(source) -> bool:
    """Whether what :func:`load_for_face` read is a setpoint stream (else a trajectory)."""
    return isinstance(source, Setpoints)


ANGLE_LIMIT_DEG = 360.0
"""The command line's angles are degrees within ±360: beyond a turn they are almost surely radians
or a slip, and are refused."""


def number(word: str, name: str, unit: str, limit: float) -> float:
    """``word`` as a finite number within ±``limit`` [unit], or a one-line PlanError naming it."""
    try:
        v = float(word)
    except ValueError:
        raise PlanError(f"{name} {escape(word, 80)!r}: not a number [{unit}]") from None
    if not math.isfinite(v):
        raise PlanError(f"{name} {escape(word, 80)!r}: must be a finite number [{unit}]")
    if abs(v) > limit:
        words = {"deg": "degrees", "m": "metres"}[unit]
        raise PlanError(f"{name} {escape(word, 80)!r}: must be within ±{limit:g} {unit} (the command line "
                        f"takes {words})")
    return v


def parse_pose(text: str):
    """``--pose 'th1,th2,th3,th4,th5'`` [deg] -> the link angles [rad], each as ``fk`` takes it
    (:func:`number`, within ±:data:`ANGLE_LIMIT_DEG`)."""
    words = text.replace(" ", "").split(",")
    if len(words) != 5:
        raise PlanError(f"--pose {show_value(text)}: give five link angles in degrees, e.g. '0,-90,0,0,0' "
                        "or 0 -90 0 0 0")
    return np.deg2rad([number(w, f"--pose TH{k + 1}", "deg", ANGLE_LIMIT_DEG) for k, w in enumerate(words)])


def tool_option(text: str | None) -> Tool:
    """``--tool L6,LAMBDA6`` [m] as a :class:`~irb6_plan.kinematics.Tool`, each length checked by
    the task file's own bound of ``tool.l6`` and ``tool.lambda6`` (:data:`irb6_plan.task.TOOL_KEYS`);
    None: the flange. Anything else is a PlanError naming the option, the value and the reason."""
    if text is None:
        return FLANGE  # no --tool: the flange, said so by name
    words = text.replace(" ", "").split(",")
    keys = {k.toml: k for k in TOOL_KEYS}
    if len(words) != 2:
        raise PlanError(f"--tool {escape(text, 80)!r}: give {TOOL_FORM} [m], two numbers (a comma or a space between)")
    values = []
    for name, word in zip(("l6", "lambda6"), words, strict=True):
        try:
            value = float(word)
            slip = tool_length_slip(value, "write {}", mm_only=True)
            if slip:  # the task file's rule and words for a length in mm
                raise PlanError(f"--tool {escape(text, 80)!r}: {name} = {value:g} {slip}")
            keys[name].check(keys[name].field, value)
        except ValueError:
            raise PlanError(f"--tool {escape(text, 80)!r}: {name} {escape(word, 40)!r} is not a number [m]") from None
        except TaskError as exc:
            raise PlanError(f"--tool {escape(text, 80)!r}: {name} {exc.reason} (a length [m], bounded as a "
                            f"task file's {keys[name].field})") from None
        values.append(value)
    return Tool(*values)
