"""Reading setpoints back: :func:`read_setpoints` loads the CSV that ``irb6-plan servo`` writes
with its ``OUT.csv.meta.json`` sidecar into a :class:`~irb6_plan.servo.Setpoints` (the same
arrays, the task the stream was made for, with its tool and robot, and the
:class:`~irb6_plan.summary.SetpointSummary` with the limits, the period and the timing);
:func:`setpoint_limits` gives those limits as a :class:`~irb6_plan.params.MotionLimits`.

A setpoint CSV without its sidecar, or the ROS 2 JointTrajectory JSON (which records neither
the task nor the limits), is a PlanError saying so: nothing is guessed from the rows.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np

from .errors import PlanError, escape
from .trajectory_io import SETPOINTS_FORMAT, meta_path, read_csv, require_coordinates

__all__ = ["missing_sidecar", "read_setpoints", "setpoint_limits"]


def read_setpoints(path: str | Path, meta: dict | None = None):
    """A :class:`~irb6_plan.servo.Setpoints` from a setpoint CSV written by
    :meth:`~irb6_plan.servo.Setpoints.write` and its sidecar: the arrays (to the last bit of the
    file's %.17g degrees, in radians), the task (from its TOML text, with its source, tool and robot) and
    the summary. The CSV and the sidecar are each read once (``meta``: the sidecar's parsed
    JSON, if the caller has read it already). Anything else (no sidecar, the JointTrajectory
    JSON, a damaged file) is a PlanError naming the file and what to do."""
    import tomllib

    from .servo import SETPOINT_COLUMNS, Setpoints
    from .summary import SetpointSummary, record_from_json
    from .task import parse_task

    p = Path(path)
    shown = escape(p, 4096)
    side = meta_path(p)
    if p.suffix.lower() == ".json":
        raise PlanError(f"{shown}: a ROS 2 JointTrajectory records neither the task (its tool, its robot) nor "
                        "the limits; view or plot the setpoint CSV of irb6-plan servo, with its sidecar")
    if p.suffix.lower() != ".csv":
        raise PlanError(f"{shown}: unknown setpoint format {p.suffix!r}; use the .csv of irb6-plan servo")
    try:
        cols = read_csv(p)
        require_coordinates(cols, SETPOINT_COLUMNS, "a setpoint CSV")
    except OSError as exc:
        raise PlanError(f"{shown}: cannot read it ({escape(exc.strerror or exc, 200)})") from None
    except (ValueError, IndexError, KeyError) as exc:
        raise PlanError(f"{shown}: not a setpoint CSV written by irb6-plan servo ({escape(exc, 200)})") from None
    try:
        meta = json.loads(side.read_text(encoding="utf-8")) if meta is None else meta
    except FileNotFoundError:
        raise PlanError(missing_sidecar(p, setpoints=True)) from None
    except (OSError, ValueError) as exc:
        raise PlanError(f"{escape(side, 4096)}: not a setpoint sidecar ({escape(exc, 200)})") from None
    try:
        if not isinstance(meta, dict) or meta.get("format") != SETPOINTS_FORMAT:
            raise ValueError(f"its format is {meta.get('format') if isinstance(meta, dict) else None!r}, "
                             f"not {SETPOINTS_FORMAT!r}")
        task = parse_task(tomllib.loads(meta["task_toml"]), meta["task_source"])
        summary = record_from_json(SetpointSummary, meta["summary"])
    except PlanError as exc:
        raise PlanError(f"{escape(side, 4096)}: its task: {exc}") from None
    except (ValueError, KeyError, TypeError, IndexError) as exc:
        raise PlanError(f"{escape(side, 4096)}: not a setpoint sidecar ({type(exc).__name__}: {escape(exc, 200)})"
                        ) from None
    n = len(cols["t_s"])

    def stack(pattern: str):
        return np.deg2rad(np.stack([np.asarray(cols[pattern.format(i)], dtype=float) for i in range(1, 6)], -1))

    def optional(name: str, fill, dtype=float):
        return np.asarray(cols[name], dtype=dtype) if name in cols else np.full(n, fill, dtype=dtype)

    nan5 = np.full((n, 5), np.nan)
    return Setpoints(
        task=task, summary=summary, t_s=np.asarray(cols["t_s"], dtype=float),
        actuator_rad=stack("act{}_deg"), actuator_velocity_rad_s=stack("vel{}_deg_s"),
        actuator_acceleration_rad_s2=stack("acc{}_deg_s2"), link_rad=stack("link{}_deg"),
        link_velocity_rad_s=stack("link_vel{}_deg_s") if "link_vel1_deg_s" in cols else nan5,
        link_acceleration_rad_s2=stack("link_acc{}_deg_s2") if "link_acc1_deg_s2" in cols else nan5,
        position_m=np.stack([np.asarray(cols[a], dtype=float) for a in ("x_m", "y_m", "z_m")], -1),
        path_distance_m=optional("path_distance_m", np.nan), segment=optional("segment", -1, int),
        path_parameter=optional("path_parameter", np.nan))


def setpoint_limits(setpoints):
    """The :class:`~irb6_plan.params.MotionLimits` a :class:`~irb6_plan.servo.Setpoints` was made
    with (its summary's limits [deg] and period [s])."""
    from .servo import limits_from_meta

    return limits_from_meta({"limits": dataclasses.asdict(setpoints.summary.limits),
                             "period_s": setpoints.summary.period_s})


def missing_sidecar(csv_path: str | Path, setpoints: bool = False) -> str:
    """The one line that refuses a CSV whose sidecar is missing, naming it and what to do."""
    p = Path(csv_path)
    side = escape(meta_path(p).name, 4096)
    if setpoints:
        return (f"{escape(p, 4096)}: its sidecar {side} is missing (it carries the task, and so the tool and the "
                f"robot, and the limits); keep {side} beside the CSV, or run irb6-plan servo on the task again")
    return (f"{escape(p, 4096)}: its sidecar {side} is missing (it carries the task, and so the tool, DP and "
            f"the robot); keep {side} beside the CSV, plan the task again, or give the task file (.toml) instead")
