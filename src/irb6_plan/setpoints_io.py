"""The setpoint files: :func:`write_setpoints` writes a :class:`~irb6_plan.setpoints.Setpoints`
as the CSV, as the ROS 2 JointTrajectory JSON or as a ROS 2 bag (``.mcap``, with the optional
``rosbags``), each with its ``OUT.meta.json`` sidecar (:func:`setpoints_meta`: the task and its
arm, the limits, the period and the summary); :func:`read_setpoints` loads the CSV with its
sidecar back into a :class:`~irb6_plan.setpoints.Setpoints` (the same arrays, the task the
stream was made for, with its tool and robot, and the
:class:`~irb6_plan.summary.SetpointSummary` with the limits, the period and the timing);
:func:`setpoint_limits` gives those limits as a :class:`~irb6_plan.params.MotionLimits`. The
columns are :data:`~irb6_plan.trajectory_columns.SETPOINT_TABLE`. No file holds a ``-0.0``.

A setpoint CSV without its sidecar is a PlanError saying so: nothing is guessed from the rows.
The JointTrajectory JSON and the bag hold the URDF's joints only (not the motors' coordinates,
nor the tool points), so they are not read back: a PlanError names the CSV to read instead.
"""

from __future__ import annotations

import dataclasses
import importlib.util
import io
import json
import tempfile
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

__all__ = ["JOINT_STATES_TOPIC", "JOINT_TRAJECTORY_TOPIC", "ROS_EXTRA", "SETPOINT_SUFFIXES", "joint_trajectory",
           "limits_from_meta", "mcap_bytes", "missing_sidecar", "read_setpoints", "ros_missing", "setpoint_limits",
           "setpoints_bytes", "setpoints_csv_text", "setpoints_meta", "write_setpoints"]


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


def _urdf_stream(sp: Setpoints):
    """The stream in the URDF's joints (:data:`irb6_plan.urdf.JOINT_NAMES`): positions [rad],
    velocities [rad/s], accelerations [rad/s²] (n, 5), without a ``-0.0`` (+ 0.0: a sign of
    zero is no information), and each setpoint's time from the first [ns] (n,)."""
    pos, vel, acc = (link_to_urdf(a) + 0.0 for a in (sp.link_rad, sp.link_velocity_rad_s,
                                                     sp.link_acceleration_rad_s2))
    ns = np.rint((sp.t_s - sp.t_s[0]) * 1e9).astype(np.int64)
    return pos, vel, acc, ns


def joint_trajectory(sp: Setpoints) -> dict:
    """The fields of ROS 2 ``trajectory_msgs/msg/JointTrajectory``: the URDF's joints
    (:data:`irb6_plan.urdf.JOINT_NAMES`), positions [rad], velocities [rad/s] and
    accelerations [rad/s²] in the URDF's relative joint coordinates (q3 = Θ'3 − Θ'2,
    q4 = Θ'4 − Θ'3: linear, so the rates map the same way), time from the first setpoint.
    For a robot with a controller model (synchro positions: the IRp-6) one more key,
    ``controller``: its motor positions [rad of motor shaft from the encoder index] and its
    relative joints [rad], one row per point (the CSV's ``motor*_rad`` and ``joint*_rad``),
    under names of their own (``motor1``.., ``controller_joint1``..), never the URDF's."""
    pos, vel, acc, ns = _urdf_stream(sp)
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
            "motor_positions_rad": (sp.motor_rad + 0.0).tolist(),
            "joint_names": [f"controller_joint{i}" for i in range(1, 6)],
            "joint_positions_rad": (sp.controller_joint_rad + 0.0).tolist(),
        }
    return out


def setpoints_meta(sp: Setpoints) -> dict:
    """The setpoints' metadata, the CSV's sidecar: the task (TOML text, source), the limits
    [deg, s] and the summary (``dataclasses.asdict`` of the records)."""
    return {MetaKey.FORMAT: SETPOINTS_FORMAT, **task_meta(sp.task),
            MetaKey.LIMITS: dataclasses.asdict(sp.summary.limits), MetaKey.PERIOD: sp.summary.period_s,
            MetaKey.SUMMARY: json_ready(dataclasses.asdict(sp.summary))}


SETPOINT_SUFFIXES = (".csv", ".json", ".mcap")
"""The setpoint files' formats, by suffix: the CSV, the ROS 2 JointTrajectory JSON, the ROS 2 bag."""
ROS_EXTRA = "ros"
"""The optional extra (pyproject.toml) that brings ``rosbags``, which writes the ``.mcap`` bag."""
JOINT_TRAJECTORY_TOPIC, JOINT_STATES_TOPIC = "/joint_trajectory", "/joint_states"
"""The bag's topics: the whole ``trajectory_msgs/msg/JointTrajectory`` once, one
``sensor_msgs/msg/JointState`` a setpoint."""


def ros_missing(path: str | Path) -> str | None:
    """The one line that refuses ``path`` when it asks for a ROS 2 bag (``.mcap``) and the
    ``rosbags`` library is not installed (None otherwise): found without importing it."""
    if Path(path).suffix.lower() != ".mcap" or importlib.util.find_spec("rosbags") is not None:
        return None
    return (f"{escape(path, 4096)}: a ROS 2 bag (.mcap) is written by the rosbags library, which is not installed: "
            f"pip install 'irb6_plan[{ROS_EXTRA}]' (or write .csv or .json)")


def _bag_messages(sp: Setpoints, ts):
    """(topic, message type, [(time [ns], message)]) of the bag, in the typestore ``ts``: the
    JointTrajectory at 0 (:func:`joint_trajectory`'s fields) and a JointState a setpoint,
    stamped at its time from the first setpoint (the servo period apart)."""
    T = ts.types
    pos, vel, acc, ns = _urdf_stream(sp)
    names, none = list(JOINT_NAMES), np.empty(0)

    def stamp(t: int):
        return T["builtin_interfaces/msg/Time"](sec=int(t // 1_000_000_000), nanosec=int(t % 1_000_000_000))

    def header(t: int):
        return T["std_msgs/msg/Header"](stamp=stamp(t), frame_id="base")

    points = [T["trajectory_msgs/msg/JointTrajectoryPoint"](
        positions=pos[k], velocities=vel[k], accelerations=acc[k], effort=none,
        time_from_start=T["builtin_interfaces/msg/Duration"](sec=int(ns[k] // 1_000_000_000),
                                                             nanosec=int(ns[k] % 1_000_000_000)))
        for k in range(len(ns))]
    trajectory = T["trajectory_msgs/msg/JointTrajectory"](header=header(0), joint_names=names, points=points)
    states = [(int(t), T["sensor_msgs/msg/JointState"](header=header(int(t)), name=names, position=pos[k],
                                                       velocity=vel[k], effort=none)) for k, t in enumerate(ns)]
    return [(JOINT_TRAJECTORY_TOPIC, "trajectory_msgs/msg/JointTrajectory", [(0, trajectory)]),
            (JOINT_STATES_TOPIC, "sensor_msgs/msg/JointState", states)]


def mcap_bytes(sp: Setpoints) -> bytes:
    """The ROS 2 bag (MCAP storage, rosbag2 version 9, ROS 2 Humble's message definitions) of the
    stream: :data:`JOINT_TRAJECTORY_TOPIC` and :data:`JOINT_STATES_TOPIC` (:func:`_bag_messages`).
    rosbags writes a bag folder; its one ``.mcap`` file is the output (ROS 2 and rosbags read a
    lone ``.mcap``). PlanError if rosbags is not installed."""
    try:
        from rosbags.rosbag2 import StoragePlugin, Writer  # optional extra `ros`, only when a bag is written
        from rosbags.typesys import Stores, get_typestore  # optional extra `ros`, only when a bag is written
    except ImportError:
        raise PlanError(ros_missing("SETPOINTS.mcap") or "rosbags cannot be imported") from None
    ts = get_typestore(Stores.ROS2_HUMBLE)
    with tempfile.TemporaryDirectory(prefix="irb6-bag-") as tmp:
        bag = Path(tmp) / "setpoints"
        with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
            for topic, msgtype, messages in _bag_messages(sp, ts):
                conn = writer.add_connection(topic, msgtype, typestore=ts)
                for t, msg in messages:
                    writer.write(conn, t, ts.serialize_cdr(msg, msgtype))
        return (bag / f"{bag.name}.mcap").read_bytes()


def setpoints_bytes(sp: Setpoints, suffix: str) -> bytes:
    """The file of the stream in the format of ``suffix`` (:data:`SETPOINT_SUFFIXES`)."""
    if suffix == ".csv":
        return setpoints_csv_text(sp).encode()
    if suffix == ".json":
        return (json.dumps(joint_trajectory(sp), allow_nan=False) + "\n").encode()
    return mcap_bytes(sp)


def write_setpoints(sp: Setpoints, path: str | Path) -> Path:
    """Write by suffix, ``.csv``, ``.json`` (JointTrajectory) or ``.mcap`` (ROS 2 bag), atomically,
    with its sidecar ``path.meta.json`` (:func:`setpoints_meta`: the task, the arm, the limits,
    the period, the summary) where the folder takes its name."""
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in SETPOINT_SUFFIXES:
        raise ValueError(f"output {p}: unknown format {suffix!r}; use " + ", ".join(SETPOINT_SUFFIXES))
    data = setpoints_bytes(sp, suffix)
    if not sidecar_fits(p):
        return atomic_write(p, lambda fh: fh.write(data))
    # Beside the file: the limits it was made with (so that `plot` measures against them), the
    # period, the task and its arm, as a plan's CSV has.
    return write_with_sidecar(p, lambda fh: fh.write(data), setpoints_meta(sp),
                              rows=None if suffix == ".csv" else len(sp))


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
    if p.suffix.lower() in (".json", ".mcap"):
        raise PlanError(f"{shown}: a ROS 2 JointTrajectory records neither the task's motor coordinates nor the "
                        "tool points (its sidecar has the task and the limits); view or plot the setpoint CSV "
                        "of irb6-plan servo, with its sidecar")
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
