"""The task's records validate themselves (``__post_init__``): a task changed with
``dataclasses.replace`` fails as its file would, with the file's key and the value; and plan()
checks its own enumerated argument."""

import math
import tomllib
from dataclasses import replace

import pytest

from irb6_plan import IRP6P, Tool, load_task, plan, task_io
from irb6_plan.errors import KinematicsInputError, TaskError
from irb6_plan.task import NondefinedOrientation, Obstacle, WorkpieceFrame
from irb6_plan.task_io import parse_task, task_data

TASK = load_task("examples/paper_example.toml")
G, F0, S0 = TASK.generation, TASK.fulcrums[0], TASK.segments[0]

# (what is changed, the key named, the value named (None: none shown))
CASES = {
    "kind=acurate": (lambda: replace(TASK, generation=replace(G, kind="acurate")), "generation.kind", "'acurate'"),
    "DP=-1": (lambda: replace(G, dp_m=-1.0), "generation.DP", "-1.0"),
    "DP=nan": (lambda: replace(G, dp_m=math.nan), "generation.DP", "nan"),
    "DP=1e9": (lambda: replace(G, dp_m=1e9), "generation.DP", "1000000000.0"),
    "DP='0.1'": (lambda: replace(G, dp_m="0.1"), "generation.DP", "'0.1'"),
    "DF=nan": (lambda: replace(G, df_deg=math.nan), "generation.DF", "nan"),
    "DF=720": (lambda: replace(G, df_deg=720.0), "generation.DF", "720.0"),
    "DFW=None rough": (lambda: replace(G, dfw_deg=None), "generation.DFW", None),
    "DFW=-2": (lambda: replace(G, dfw_deg=-2.0), "generation.DFW", "-2.0"),
    "window=jmp": (lambda: replace(G, window="jmp"), "generation.window", "'jmp'"),
    "window=JUMP": (lambda: replace(G, window="JUMP"), "generation.window", "'JUMP'"),
    "singular=closest": (lambda: replace(G, singular="closest"), "generation.singular", "'closest'"),
    "max_fulcrums=-5": (lambda: replace(G, max_fulcrums=-5), "generation.max_fulcrums", "-5"),
    "max_fulcrums=2.5": (lambda: replace(G, max_fulcrums=2.5), "generation.max_fulcrums", "2.5"),
    "constraint_tol=-1": (lambda: replace(G, constraint_tol_m=-1.0), "generation.constraint_tol", "-1.0"),
    "constraint_tol=nan": (lambda: replace(G, constraint_tol_m=math.nan), "generation.constraint_tol", "nan"),
    "max_correction=-1": (lambda: replace(G, max_correction_m=-1.0), "generation.max_correction", "-1.0"),
    "clearance=nan": (lambda: replace(G, clearance_m=math.nan), "generation.clearance", "nan"),
    "clearance=-1": (lambda: replace(G, clearance_m=-1.0), "generation.clearance", "-1.0"),
    "choices=(-1,)": (lambda: replace(G, choices=(-1,)), "generation.choices", "[-1]"),
    "segment shape=circle": (lambda: replace(S0, shape="circle"), "segment.shape", "'circle'"),
    "segment dT=0": (lambda: replace(S0, dt_s=0.0), "segment.dT", "0.0"),
    "segment dT=nan": (lambda: replace(S0, dt_s=math.nan), "segment.dT", "nan"),
    "fulcrum T=nan": (lambda: replace(F0, time_s=math.nan), "fulcrum.T", "nan"),
    "fulcrum position nan": (lambda: replace(F0, position_m=(math.nan, 0.0, 1.0)), "fulcrum.position[0]", "nan"),
    "fulcrum position 2-tuple": (lambda: replace(F0, position_m=(0.0, 1.0)), "fulcrum.position", "[0.0, 1.0]"),
    "orientation frame=polar": (lambda: replace(F0.orientation, frame="polar"), "orientation.frame", "'polar'"),
    "orientation euler nan": (lambda: replace(F0.orientation, euler_deg=(math.nan, 0.0, 0.0)),
                              "orientation.euler[0]", "nan"),
    "orientation auto non-cartesian": (lambda: replace(F0.orientation, frame="cylindrical", phi_auto=True),
                                       "orientation.euler", "'cylindrical'"),
    "nondefined psi nan": (lambda: NondefinedOrientation(math.nan), "orientation.psi", "nan"),
    "orientation a dict": (lambda: replace(F0, orientation={"euler": [0, 0, 0]}), "fulcrum.orientation", None),
    "times decreasing": (lambda: replace(TASK, fulcrums=TASK.fulcrums[::-1]), "fulcrum[1].T", "0.0"),
    "segments count": (lambda: replace(TASK, segments=()), "segment", "'0 segments'"),
    "tool_radius=-1": (lambda: replace(TASK, tool_radius_m=-1.0), "tool.radius", "-1.0"),
    "robot a str": (lambda: replace(TASK, robot="irp6p"), "robot", "'irp6p'"),
    "obstacle shape=cone": (lambda: Obstacle("cone", (0.0, 0.0, 0.0)), "obstacle.shape", "'cone'"),
    "obstacle attached=floor": (lambda: Obstacle("box", (0.0, 0.0, 0.0), size_m=(1.0, 1.0, 1.0), attached="floor"),
                                "obstacle.attached", "'floor'"),
    "obstacle sphere radius -1": (lambda: Obstacle("sphere", (0.0, 0.0, 0.0), radius_m=-1.0), "obstacle.radius",
                                  "-1.0"),
    "frame position nan": (lambda: WorkpieceFrame((math.nan, 0.0, 0.0)), "frame.position[0]", "nan"),
    # the kinematics' Tool refuses a non-finite length itself; a negative λ6 is geometry there,
    # refused by the Task as the file's reader refuses it
    "tool l6 nan": (lambda: Tool(math.nan, 0.1), None, None),
    "tool lambda6 -1": (lambda: replace(TASK, tool=Tool(0.0, -1.0)), "tool.lambda6", "-1.0"),
}


@pytest.mark.parametrize("name", list(CASES))
def test_a_bad_record_is_refused_as_its_file_would_be(name):
    make, key, value = CASES[name]
    if key is None:
        with pytest.raises(KinematicsInputError, match="Tool.l6 must be a finite number"):
            make()
        return
    with pytest.raises(TaskError) as exc:
        make()
    assert exc.value.key == key
    if value is not None:
        assert f"key '{key}' = {value}: " in str(exc.value)


def test_the_file_reader_names_the_same_rule_by_the_file_key():
    data = task_data(TASK)
    data["fulcrum"][1]["position"][2] = 1e3
    with pytest.raises(TaskError, match=r"key 'fulcrum\[1\]\.position\[2\]' = 1000\.0: must be within ±100 m"):
        parse_task(data, "t.toml")
    data = task_data(TASK)
    data["segment"][0]["dT"] = -1.0
    with pytest.raises(TaskError, match=r"^t\.toml: key 'segment\[0\]\.dT' = -1\.0: must be > 0$"):
        parse_task(data, "t.toml")
    data = task_data(TASK)
    data["obstacle"] = [{"shape": "sphere", "position": [0.0, 0.0, 0.0], "radius": 0.1, "attached": "floor"}]
    with pytest.raises(TaskError, match=r"key 'obstacle\[0\]\.attached' = 'floor': must be one of 'base'"):
        parse_task(data, "t.toml")


def test_an_unnamed_obstacle_is_named_by_its_place_as_in_a_file():
    ball = Obstacle("sphere", (2.0, 0.0, 0.0), radius_m=0.1)
    assert ball.name == ""
    task = replace(TASK, obstacles=(ball, replace(ball, position_m=(-2.0, 0.0, 0.0))))
    assert [o.name for o in task.obstacles] == ["obstacle[0]", "obstacle[1]"]
    with pytest.raises(TaskError, match=r"key 'obstacle\[1\]\.name' = 'a': another obstacle has this name"):
        replace(TASK, obstacles=(replace(ball, name="a"), replace(ball, name="a")))


def test_a_good_robot_record_is_taken():
    assert replace(TASK, robot=IRP6P).robot is IRP6P


def test_plan_checks_on_collision():
    with pytest.raises(TaskError, match=r"key 'on_collision' = 'eror'"):
        plan(TASK, on_collision="eror", verify=False, alternatives=False)


DECLARED = {  # each table's declaration and the record its fields are on
    "tool": ("TOOL_KEYS", None), "generation": ("GENERATION_KEYS", "Generation"),
    "fulcrum": ("FULCRUM_KEYS", "MainFulcrum"), "orientation.euler": ("EULER_KEYS", "DefinedOrientation"),
    "orientation.psi": ("PSI_KEYS", "NondefinedOrientation"), "segment": ("SEGMENT_KEYS", "Segment"),
    "frame": ("FRAME_KEYS", "WorkpieceFrame"), "obstacle": ("OBSTACLE_KEYS", "Obstacle"),
    "limits": ("LIMITS_KEYS", None), "robot": ("ROBOT_KEYS", None),
}


def test_every_task_key_is_declared_once():
    """Each key of a task file has one declaration (task.Key): the records' fields and
    defaults, the reader's valid keys, task_data's and task_to_toml's keys all come from it, and
    task.py spells no key's name anywhere else."""
    import ast
    import dataclasses
    import tomllib
    import typing
    from pathlib import Path

    from irb6_plan import task as tk

    kinds = set(typing.get_args(tk.FormName))
    assert set(task_io.FORMS) == kinds and set(tk.HELD) <= kinds  # each kind read, written and held once
    for table, (decl, record) in DECLARED.items():
        keys = getattr(tk, decl)
        assert {k.form for k in keys} <= kinds, table
        assert len({k.toml for k in keys}) == len(keys) and len({k.field for k in keys}) == len(keys), table
        if record is None:
            continue
        fields = {f.name: f for f in dataclasses.fields(getattr(tk, record))}
        assert {k.field for k in keys} == set(fields) - {"phi_auto"}, table  # phi_auto: the euler key's "auto"
        for k in keys:  # a record's default is its key's
            f = fields[k.field]
            if f.default is not dataclasses.MISSING and k.default is not tk.REQUIRED:
                assert f.default == k.default, (table, k.toml)
    # the reader's valid keys are the declaration's
    for table in ("tool", "generation", "segment", "frame", "limits", "robot"):
        data = task_data(replace(TASK, frame=WorkpieceFrame((0.0, 0.0, 0.0)), robot=IRP6P))
        data.setdefault("limits", {})
        part = data[table][0] if isinstance(data[table], list) else data[table]
        part["nonsense"] = 1
        valid = ", ".join(sorted(k.toml for k in getattr(tk, DECLARED[table][0])))
        with pytest.raises(TaskError, match=f"valid keys here: {valid}$"):
            parse_task(data, "t.toml")
    # what is written back is declared, in the declared order
    text = task_io.task_to_toml(TASK)
    assert parse_task(tomllib.loads(text), TASK.source) == TASK
    written = [line.split(" = ")[0] for line in text.splitlines() if " = " in line and "[" not in line.split(" = ")[0]]
    generation = [k.toml for k in tk.GENERATION_KEYS]
    shown = [w for w in written if w in generation]
    assert shown == sorted(shown, key=generation.index)
    assert set(task_data(TASK)["generation"]) <= set(generation)
    # task.py and task_io.py spell a key's name only in its declaration (the table names aside,
    # and the inline orientation's keys and the obstacle's shape, which the reader reads first:
    # they choose the rest)
    names = {k.toml for decl, _ in DECLARED.values() for k in getattr(tk, decl)}
    exempt = set(tk.TABLES) | {"orientation", "euler", "psi", "frame", "shape"}
    for module in (tk, task_io):
        tree = ast.parse(Path(module.__file__).read_text(encoding="utf-8"))
        calls = [n for n in ast.walk(tree) if isinstance(n, ast.Call)]
        declaring = [n for n in calls if getattr(n.func, "id", "") in ("Key", "_default")]
        inside = {id(m) for n in declaring for m in ast.walk(n)}
        spelled = {n.value for n in ast.walk(tree)
                   if isinstance(n, ast.Constant) and n.value in names - exempt and id(n) not in inside}
        assert not spelled, module.__name__


def test_a_hand_built_record_holds_what_the_reader_would():
    """Numbers as floats, Euler angles and Ψ within one turn, as the file's reader gives them:
    a record is as read when it is built, by hand too (nothing converts it again later)."""
    from irb6_plan.task import DefinedOrientation, MainFulcrum

    first = replace(TASK.fulcrums[0], time_s=0, orientation=DefinedOrientation((400.0, -370.0, 725)))
    hand = replace(TASK, tool=Tool(0, 0), fulcrums=(first, *TASK.fulcrums[1:]))
    assert type(hand.tool.l6) is float and type(hand.fulcrums[0].time_s) is float
    assert hand.fulcrums[0].orientation.euler_deg == (40.0, -10.0, 5.0)
    assert NondefinedOrientation(-725).psi_deg == -5.0 and type(NondefinedOrientation(30).psi_deg) is float
    assert MainFulcrum((1, 0, 2), 1, NondefinedOrientation(0.0)).position_m == (1.0, 0.0, 2.0)
    assert type(replace(G, dp_m=1).dp_m) is float and replace(G, dfw_deg=None, kind="free").dfw_deg is None
    assert Obstacle("sphere", (0, 0, 1), radius_m=1).radius_m == 1.0
    text = task_io.task_to_toml(hand)
    assert parse_task(tomllib.loads(text), TASK.source) == hand  # the file's task is the hand-built one
    with pytest.raises(TaskError, match=r"key 'fulcrum.T' = .*: is beyond the range of floating-point numbers"):
        replace(first, time_s=10**400)


def test_plan_takes_a_task_as_built_and_refuses_what_is_not_one(monkeypatch):
    """plan() does not convert or check a Task again (no pass through the file's reader or
    writer); an object that is not a Task is a one-line TaskError."""
    from irb6_plan.task import validate_task

    def no(*args, **kwargs):
        raise AssertionError("the task went through the file's reader or writer again")

    from helpers import line_task

    task, _ = line_task((0.6, 0.0, 1.0), (0.6, 0.05, 1.0), kind="free", dt=0.1)
    for name in ("parse_task", "task_data", "_table_data", "_read_orientation"):
        monkeypatch.setattr(task_io, name, no)
    assert validate_task(TASK) is TASK
    assert len(plan(task, verify=False, alternatives=False)) > 2
    with pytest.raises(TaskError, match=r"^<task>: not a valid Task object \('dict' object has no attribute"):
        plan({"fulcrums": ()}, verify=False)


def test_hand_built_limits_are_what_a_file_can_say():
    """[limits] are degrees in the file: a MotionLimits (radians) whose degrees overflow is refused
    by the task, naming the key (1e307 rad/s is inf deg/s)."""
    from irb6_plan.params import CONTROLLER_LIMITS

    huge = replace(CONTROLLER_LIMITS, motor_velocity_rad_s=(1e307,) * 5)
    with pytest.raises(TaskError, match=r"^key 'limits.motor_velocity_deg_s\[0\]' = inf: must be finite$"):
        replace(TASK, limits=huge)
    assert replace(TASK, limits=replace(CONTROLLER_LIMITS, period_s=0.004)).limits.period_s == 0.004




def test_the_dialog_builds_the_records_and_names_their_bounds(monkeypatch):
    """The dialog builds the task's records from its answers (no file's dict read back): an MFP
    beyond a record's bound, and a DP beyond its key's (within ±100 m), are asked again with the
    records' words."""
    from irb6_plan.dialog import DEFAULTS_EXAMPLE, run_dialog

    defaults = task_io.load_task(task_io.example_path(DEFAULTS_EXAMPLE))  # the offered answers: a file

    def no(*args, **kwargs):
        raise AssertionError("the dialog went through the file's reader")

    monkeypatch.setattr(task_io, "parse_task", no)
    answers = ["0", "0.16", "1000", "0.001", "2", "1000 0 1", "0", "no", "0",  # beyond ±100 m: asked again
               "-0.6 0.6 1", "0", "yes", "no", "495 359 0", "line", "0.004",
               "-0.65 0.6 1", "1", "no", "-400", "free"]
    said: list[str] = []
    it = iter(answers)
    task, text = run_dialog(input_fn=lambda prompt: next(it), print_fn=lambda *a: said.append(" ".join(map(str, a))),
                            defaults=defaults)
    assert any("key 'fulcrum.position[0]' = 1000.0: must be within ±100 m; MFP 1 again" in s for s in said)
    assert "  not accepted: key 'generation.DP' = 1000.0: must be within ±100" in said  # by the key's own bound
    assert task.fulcrums[0].orientation.euler_deg == (135.0, 359.0, 0.0)  # one turn, as a file's
    assert task.fulcrums[1].orientation.psi_deg == -40.0 and task.effective_df_deg == 360.0
    assert task.source == "<dialog>" and task.generation.dp_m == 0.001
