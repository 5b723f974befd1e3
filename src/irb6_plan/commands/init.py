"""``irb6-plan init TASK.toml [--force]``: a commented template task, a straight line that plans
as written (and is feasible at its own times), to edit into one's own. An existing file is not
overwritten without ``--force`` (exit 2, nothing written)."""

from __future__ import annotations

import shlex

from ..errors import PlanError, escape
from ..trajectory_io import atomic_write_text, check_output

TEMPLATE = '''\
# A task for irb6-plan: the tool point moves along a straight line 0.2 m long in 4 s, its
# roll axis horizontal (the project's docs/plan2.md, "The task file", has every key). Plan it with
#   irb6-plan plan {name} -o {stem}.csv
# Lengths are metres, angles degrees, times seconds.

[tool]
l6 = 0.0          # m, the tool point's offset along the flange's x axis
lambda6 = 0.16    # m, the tool's length along the roll axis beyond the flange

[generation]
kind = "rough"    # "free" (AFPs only) | "rough" | "accurate" (AIFPs between them too)
DP = 0.001        # m, the diameter of the tube around the path the tool point stays in
DF = 30.0         # deg, the admissible orientation error (360 where an orientation is not given)
DFW = 2.0         # deg, sets how finely the actuator coordinates are divided (rough, accurate)

[[fulcrum]]                         # a main fulcrum (MFP): where the tool point is, and when
position = [0.9, -0.1, 1.1]         # m, in the robot's base frame (z up the column)
T = 0.0                             # s
orientation = {{ euler = ["auto", 90.0, 30.0] }}
# Φ Θ Ψ [deg], ZYZ Euler angles; Φ "auto": the Φ that the 5-axis arm can reach. Or:
# orientation = {{ euler = [0.0, 90.0, 0.0], frame = "cylindrical" }}  # the axes of a frame at the point
# orientation = {{ psi = 30.0 }}      # only Ψ, the turn about the tool's axis (Φ, Θ follow the position)

[[segment]]                         # the path to the next MFP
shape = "line"                      # "line" | "cylindrical" | "spherical"
dT = 0.05                           # s, the discretisation time

[[fulcrum]]
position = [0.9, 0.1, 1.1]
T = 4.0
orientation = {{ euler = ["auto", 90.0, 30.0] }}
'''
"""The template; ``{name}`` and ``{stem}`` are the file's name and its name without ``.toml``."""


def template(name: str, stem: str) -> str:
    """The template task's text for a file called ``name``."""
    return TEMPLATE.format(name=name, stem=stem)


def run(args) -> int:
    target = check_output(args.task, (".toml",))
    if target.exists() and not args.force:
        raise PlanError(f"init: {escape(args.task, 4096)} exists; nothing was written (--force overwrites it)")
    atomic_write_text(target, template(target.name, target.stem))
    plan = f"irb6-plan plan {shlex.quote(escape(args.task, 200))} -o {shlex.quote(escape(target.stem, 200) + '.csv')}"
    print(f"wrote {escape(args.task, 4096)}; plan it with `{plan}`")
    return 0
