"""The setpoint files: :func:`write_setpoints` writes a :class:`~irb6_plan.setpoints.Setpoints`
as the CSV (with its ``OUT.csv.meta.json`` sidecar: the task, the limits and the summary) or
as the ROS 2 JointTrajectory JSON; :func:`read_setpoints` loads the CSV with its sidecar back
into a :class:`~irb6_plan.setpoints.Setpoints` (the same arrays, the task the stream was made
for, with its tool and robot, and the :class:`~irb6_plan.summary.SetpointSummary` with the
limits, the period and the timing); :func:`setpoint_limits` gives those limits as a
:class:`~irb6_plan.params.MotionLimits`. The columns are
:data:`~irb6_plan.trajectory_columns.SETPOINT_TABLE`.

A setpoint CSV without its sidecar, or the ROS 2 JointTrajectory JSON (which records neither
the task nor the limits), is a PlanError saying so: nothing is guessed from the rows.
"""

from __future__ import annotations

import dataclasses
import io
import json
from pathlib import Path

import numpy as np

from .actuators import controller_arrays
from .errors import PlanError, ResourceError, escape
from .formatting import write_csv_columns
from .guards import MAX_TABLE_BYTES, read_regular
from .limit_quantities import JERK_QUANTITIES, LIMIT_QUANTITIES
from .params import IRB6, MotionLimits
from .setpoints import SETPOINT_COLUMNS, Setpoints
from .summary import SetpointSummary, record_from_json
from .trajectory_columns import SETPOINT_TABLE, record_arrays
from .trajectory_io import (
    SETPOINTS_FORMAT,
    MetaKey,
    atomic_write,
    check_pair,
    check_table,
    json_ready,
    meta_path,
    parse_csv,
    read_sidecar,
    sidecar_fits,
    task_from_meta,
    task_meta,
    write_with_sidecar,
)
from .urdf import JOINT_NAMES, link_to_urdf

__all__ = ["joint_trajectory", "limits_from_meta", "missing_sidecar", "read_setpoints", "setpoint_limits",
           "setpoints_csv_text", "setpoints_meta", "write_setpoints"]


# ----------------------------------------------------------------------------- writing


def setpoints_csv_text(sp: Setpoints) -> str:
    """The CSV (floats as %.17g: exact, so finite differences of the file are the stream's;
    :func:`irb6_plan.formatting.write_csv_columns`)."""
    # a float's -0.0 is written as 0 (+ 0.0), the stream's sign of zero being no information
    cols = {k: v + 0.0 if v.dtype.kind == "f" else v for k, v in sp.columns().items()}
    buf = io.BytesIO()
    write_csv_columns(buf, cols)
    return buf.getvalue().decode()


_CONTROLLER_NOTE = (
    "joint_names and points above are the URDF's joints (q3 = Θ'3 − Θ'2, q4 = Θ'4 − Θ'3); "
    "these are the controller's (MRROC++'s): motor positions [rad of motor shaft from the "
    "encoder index] and relative joints q = (Θ'1, Θ'2, Θ'3 − Θ'2 − 90°, Θ'4 − Θ'3, Θ'5) [rad], "
    "one row per point, the setpoint CSV's motor1_rad.. and joint1_rad.. columns")


def joint_trajectory(sp: Setpoints) -> dict:
    """The fields of ROS 2 ``trajectory_msgs/msg/JointTrajectory``: the URDF's joints
    (:data:`irb6_plan.urdf.JOINT_NAMES`), positions [rad], velocities [rad/s] and
    accelerations [rad/s²] in the URDF's relative joint coordinates (q3 = Θ'3 − Θ'2,
    q4 = Θ'4 − Θ'3: linear, so the rates map the same way), time from the first setpoint.
    For a robot with a controller model (synchro positions: the IRp-6) one more key,
    ``controller``: its motor positions [rad of motor shaft from the encoder index] and its
    relative joints [rad], one row per point (the CSV's ``motor*_rad`` and ``joint*_rad``),
    under names of their own (``motor1``.., ``controller_joint1``..), never the URDF's."""
    pos = link_to_urdf(sp.link_rad)
    vel = link_to_urdf(sp.link_velocity_rad_s)
    acc = link_to_urdf(sp.link_acceleration_rad_s2)
    ns = np.rint((sp.t_s - sp.t_s[0]) * 1e9).astype(np.int64)
    points = [{"positions": pos[k].tolist(), "velocities": vel[k].tolist(),
               "accelerations": acc[k].tolist(), "effort": [],
               "time_from_start": {"sec": int(ns[k] // 1_000_000_000), "nanosec": int(ns[k] % 1_000_000_000)}}
              for k in range(len(sp))]
    out = {"header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": "base"},
           "joint_names": list(JOINT_NAMES), "points": points}
    robot = getattr(sp.task, "robot", IRB6)
    if robot.synchro_rad is not None:
        out["controller"] = {
            "model": robot.name,
            "note": _CONTROLLER_NOTE,
            "motor_names": [f"motor{i}" for i in range(1, 6)],
            "motor_positions_rad": sp.motor_rad.tolist(),
            "joint_names": [f"controller_joint{i}" for i in range(1, 6)],
            "joint_positions_rad": sp.controller_joint_rad.tolist(),
        }
    return out


def setpoints_meta(sp: Setpoints) -> dict:
    """The setpoints' metadata, the CSV's sidecar: the task (TOML text, source), the limits
    [deg, s] and the summary (``dataclasses.asdict`` of the records)."""
    return {MetaKey.FORMAT: SETPOINTS_FORMAT, **task_meta(sp.task),
            MetaKey.LIMITS: dataclasses.asdict(sp.summary.limits), MetaKey.PERIOD: sp.summary.period_s,
            MetaKey.SUMMARY: json_ready(dataclasses.asdict(sp.summary))}


def write_setpoints(sp: Setpoints, path: str | Path) -> Path:
    """Write by suffix, ``.csv`` or ``.json`` (JointTrajectory), atomically."""
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix == ".csv":
        text = setpoints_csv_text(sp)
    elif suffix == ".json":
        text = json.dumps(joint_trajectory(sp), allow_nan=False) + "\n"
    else:
        raise ValueError(f"output {p}: unknown format {suffix!r}; use .csv or .json")
    if suffix != ".csv" or not sidecar_fits(p):
        return atomic_write(p, lambda fh: fh.write(text.encode()))
    # Beside the CSV: the limits it was made with (so that `plot` measures against them) and
    # the task, as a plan's CSV has.
    return write_with_sidecar(p, lambda fh: fh.write(text.encode()), setpoints_meta(sp))


# ----------------------------------------------------------------------------- reading


def read_setpoints(path: str | Path, meta: dict | None = None) -> Setpoints:
    """A :class:`~irb6_plan.setpoints.Setpoints` from a setpoint CSV written by
    :func:`write_setpoints` and its sidecar: the arrays (to the last bit of the file's %.17g
    degrees, in radians), the task (from its TOML text, with its source, tool and robot) and
    the summary. The CSV and the sidecar are each read once (``meta``: the sidecar's parsed
    JSON, if the caller has read it already). Anything else (no sidecar, the JointTrajectory
    JSON, a damaged file) is a PlanError naming the file and what to do."""
    p = Path(path)
    shown = escape(p, 4096)
    if p.suffix.lower() == ".json":
        raise PlanError(f"{shown}: a ROS 2 JointTrajectory records neither the task (its tool, its robot) nor "
                        "the limits; view or plot the setpoint CSV of irb6-plan servo, with its sidecar")
    if p.suffix.lower() != ".csv":
        raise PlanError(f"{shown}: unknown setpoint format {p.suffix!r}; use the .csv of irb6-plan servo")
    try:
        raw = read_regular(p, MAX_TABLE_BYTES, "setpoint CSV", memory=True)
        cols = parse_csv(raw)
        check_table(cols, SETPOINT_COLUMNS, "a setpoint CSV")
    except OSError as exc:
        raise PlanError(f"{shown}: cannot read it ({escape(exc.strerror or exc, 200)})") from None
    except MemoryError:
        raise ResourceError(f"{shown}: not enough memory to read this setpoint CSV") from None
    except (ValueError, IndexError, KeyError) as exc:
        raise PlanError(f"{shown}: not a setpoint CSV written by irb6-plan servo ({escape(exc, 200)})") from None
    task, summary, meta = _read_sidecar(p, meta)
    check_pair(p, raw, meta)
    arrays = record_arrays(cols, SETPOINT_TABLE)  # an older file's missing columns: their fill
    return Setpoints(task=task, summary=summary, **arrays,
                     **controller_arrays(task.robot, arrays["link_rad"], actuator_rad=arrays["actuator_rad"]))


def _read_sidecar(p: Path, meta: dict | None):
    """The task, the :class:`~irb6_plan.summary.SetpointSummary` and the parsed JSON of the
    setpoint CSV ``p``'s sidecar (``meta``: its parsed JSON, if read already); PlanError naming
    what is wrong."""
    side = meta_path(p)
    try:
        meta = read_sidecar(side) if meta is None else meta
    except FileNotFoundError:
        raise PlanError(missing_sidecar(p, setpoints=True)) from None
    except (OSError, ValueError) as exc:
        raise PlanError(f"{escape(side, 4096)}: not a setpoint sidecar ({escape(exc, 200)})") from None
    try:
        if not isinstance(meta, dict) or meta.get(MetaKey.FORMAT) != SETPOINTS_FORMAT:
            raise ValueError(f"its format is {meta.get(MetaKey.FORMAT) if isinstance(meta, dict) else None!r}, "
                             f"not {SETPOINTS_FORMAT!r}")
        task = task_from_meta(meta)
        summary = record_from_json(SetpointSummary, meta[MetaKey.SUMMARY])
    except PlanError as exc:
        raise PlanError(f"{escape(side, 4096)}: its task: {exc}") from None
    except (ValueError, KeyError, TypeError, IndexError, AttributeError, RecursionError) as exc:
        raise PlanError(f"{escape(side, 4096)}: not a setpoint sidecar ({type(exc).__name__}: {escape(exc, 200)})"
                        ) from None
    return task, summary, meta


def limits_from_meta(meta: dict) -> MotionLimits:
    """The :class:`MotionLimits` a setpoint file's metadata records (degrees in the file)."""
    lm = meta[MetaKey.LIMITS]
    jerks = {q.api_field: q.from_file(lm[q.file_field]) for q in JERK_QUANTITIES
             if lm.get(q.file_field) is not None}  # an older file's: derived from the accelerations
    return MotionLimits(**{q.api_field: q.from_file(lm[q.file_field]) for q in LIMIT_QUANTITIES}, **jerks,
                        period_s=float(meta[MetaKey.PERIOD]))


def setpoint_limits(setpoints):
    """The :class:`~irb6_plan.params.MotionLimits` a :class:`~irb6_plan.servo.Setpoints` was made
    with (its summary's limits [deg] and period [s])."""
    return limits_from_meta({MetaKey.LIMITS: dataclasses.asdict(setpoints.summary.limits),
                             MetaKey.PERIOD: setpoints.summary.period_s})


def missing_sidecar(csv_path: str | Path, setpoints: bool = False) -> str:
    """The one line that refuses a CSV whose sidecar is missing, naming it and what to do."""
    p = Path(csv_path)
    side = escape(meta_path(p).name, 4096)
    if setpoints:
        return (f"{escape(p, 4096)}: its sidecar {side} is missing (it carries the task, and so the tool and the "
                f"robot, and the limits); keep {side} beside the CSV, or run irb6-plan servo on the task again")
    return (f"{escape(p, 4096)}: its sidecar {side} is missing (it carries the task, and so the tool, DP and "
            f"the robot); keep {side} beside the CSV, plan the task again, or give the task file (.toml) instead")
