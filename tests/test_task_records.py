"""The task's records validate themselves (``__post_init__``): a task changed with
``dataclasses.replace`` fails as its file would, with the file's key and the value; and plan()
checks its own enumerated argument."""

import math
from dataclasses import replace

import pytest

from irb6_plan import IRP6P, Tool, load_task, plan
from irb6_plan.errors import KinematicsInputError, TaskError
from irb6_plan.task import NondefinedOrientation, Obstacle, WorkpieceFrame, parse_task, task_data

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
