"""Independent checks of a trajectory's guarantees, written without the planner's code."""

from __future__ import annotations

import math
import signal
import time
import tomllib
from importlib import resources
from pathlib import Path

import numpy as np

from irb6_plan import IRB6
from irb6_plan.cli import main
from irb6_plan.rotations import euler_zyz_to_matrix

# The agreement rule (docs/performance.md, "What is exact and what agrees"), declared here once for
# the tests. Within one machine and build a run is identical to the byte from run to run; between
# the C and the pure-Python paths, between code paths that are meant to give the same numbers
# (one pose and a batch, chunked and whole) and between machines, every discrete outcome is the
# same and floats agree within these bounds, NaN being NaN whatever its sign or payload.
KERNEL_ATOL = 1e-12  # rad or m: the kinematics of one pose or a batch
KERNEL_RTOL = 1e-12  # relative, for values far from 1 (reach, overflowing tools)
FILE_ATOL = 1e-9  # in each column's or key's own unit (m, deg, s, rad): a plan's or servo run's outputs
FILE_RTOL = 1e-9


def agree(a, b, *, atol: float = KERNEL_ATOL, rtol: float = KERNEL_RTOL) -> bool:
    """Whether a and b agree by the rule: the same type, dtype and shape; bools, ints and
    strings exactly; floats within atol + rtol·|b| where finite, equal infinities, and NaN where
    the other is NaN (any sign, any payload); ±0 are equal."""
    if type(a) is not type(b):
        return False
    if isinstance(a, (np.ndarray, np.generic)):
        if a.dtype != b.dtype or np.shape(a) != np.shape(b):
            return False
        if a.dtype.kind not in "fc":
            return bool(np.array_equal(a, b))
        x, y = np.asarray(a), np.asarray(b)
        nan = np.isnan(x)
        if not np.array_equal(nan, np.isnan(y)):
            return False
        fin = np.isfinite(x) & np.isfinite(y)
        if not np.array_equal(x[~fin & ~nan], y[~fin & ~nan]):  # infinities, where either is
            return False
        with np.errstate(over="ignore", invalid="ignore"):
            return bool(np.all(np.abs(x[fin] - y[fin]) <= atol + rtol * np.abs(y[fin])))
    if isinstance(a, float):
        return agree(np.float64(a), np.float64(b), atol=atol, rtol=rtol)
    return a is b or a == b


def assert_agree(a, b, what: str = "", *, atol: float = KERNEL_ATOL, rtol: float = KERNEL_RTOL) -> None:
    """Assert :func:`agree`, saying where and by how much they differ."""
    if agree(a, b, atol=atol, rtol=rtol):
        return
    detail = f"{type(a).__name__} vs {type(b).__name__}"
    if isinstance(a, (np.ndarray, np.generic)) and isinstance(b, (np.ndarray, np.generic)):
        detail += f", {a.dtype}{np.shape(a)} vs {b.dtype}{np.shape(b)}"
        if np.shape(a) == np.shape(b) and a.dtype.kind in "fc" and b.dtype.kind in "fc":
            with np.errstate(invalid="ignore", over="ignore"):
                d = np.abs(np.asarray(a, float) - np.asarray(b, float))
            detail += f", largest difference {np.nanmax(d) if np.isfinite(d).any() else 'nan/inf'}"
            detail += f", NaN masks equal: {np.array_equal(np.isnan(a), np.isnan(b))}"
    raise AssertionError(f"{what}: do not agree by the rule ({detail})")


STOP_SIGNALS = tuple(getattr(signal, n) for n in ("SIGINT", "SIGTERM", "SIGHUP", "SIGQUIT") if hasattr(signal, n))


def default_signals() -> None:
    """``preexec_fn`` for a child that a test sends termination signals: each at its default
    disposition, as a terminal starts a program. A shell that started the suite under ``nohup``
    or as a background job leaves SIGHUP or SIGINT ignored, the child would inherit that, and
    irb6-plan rightly keeps an ignored signal ignored."""
    for sig in STOP_SIGNALS:
        signal.signal(sig, signal.SIG_DFL)


def caught_signals(pid: int) -> int:
    """The signals the process ``pid`` catches, as Linux's /proc/PID/status bit mask ``SigCgt``."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("SigCgt:"):
            return int(line.split()[1], 16)
    return 0


def wait_for_handlers(pid: int, timeout_s: float = 60.0) -> None:
    """Wait until the process ``pid`` catches SIGHUP (which Python alone does not: irb6-plan's
    start-up guard or its run's handlers are in place), so that a signal sent next meets them,
    however slowly a loaded machine starts the interpreter. Without Linux's /proc: 2 s."""
    if not Path(f"/proc/{pid}/status").exists():
        time.sleep(2.0)
        return
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        try:
            if caught_signals(pid) & (1 << (signal.SIGHUP - 1)):
                return
        except OSError:  # the process has ended
            return
        time.sleep(0.002)


def shape_coords(p: np.ndarray, shape: str) -> np.ndarray:
    """(r, φ, z) or (ρ, φ, ϑ) of points (n, 3), φ unwrapped."""
    if shape == "cylindrical":
        c = np.stack([np.hypot(p[:, 0], p[:, 1]), np.arctan2(p[:, 1], p[:, 0]), p[:, 2]], -1)
    else:
        c = np.stack([np.linalg.norm(p, axis=1), np.arctan2(p[:, 1], p[:, 0]),
                      np.arctan2(np.hypot(p[:, 0], p[:, 1]), p[:, 2])], -1)
    c[:, 1] = np.unwrap(c[:, 1])
    return c


def distance_from_ideal(points: np.ndarray, p0: np.ndarray, p1: np.ndarray, shape: str) -> np.ndarray:
    """How far points are from the ideal path p0 -> p1 [m]: exact for a line; for curved shapes
    the deviation of their own coordinates from the straight line in (r, φ, z) / (ρ, φ, ϑ)
    space, scaled to metres (φ and ϑ by the radius)."""
    if np.allclose(p0, p1, atol=0):
        return np.linalg.norm(points - p0, axis=1)
    if shape == "line":
        d = p1 - p0
        v = points - p0
        t = v @ d / max(d @ d, 1e-300)
        return np.linalg.norm(v - t[:, None] * d, axis=1)
    c = shape_coords(np.vstack([p0, points, p1]), shape)
    c0, c1, cp = c[0], c[-1], c[1:-1]
    dc = c1 - c0
    k = int(np.argmax(np.abs(dc) * [1, c0[0], 1 if shape == "cylindrical" else c0[0]]))
    s = (cp[:, k] - c0[k]) / dc[k]
    dev = cp - (c0 + s[:, None] * dc)
    scale = np.array([1.0, cp[:, 0].mean(), 1.0 if shape == "cylindrical" else cp[:, 0].mean()])
    return np.linalg.norm(dev * scale, axis=1)


def check_guarantees(cols: dict, task, tol_path=1e-9, tol_pin=1e-9) -> dict:
    """Assert every PLAN2 guarantee on CSV-like columns; return a few measured figures."""
    from irb6_plan.pinocchio_model import IRb6Pinocchio

    kind = cols["kind"]
    pos = np.stack([cols["x_m"], cols["y_m"], cols["z_m"]], -1)
    link = np.deg2rad(np.stack([cols[f"link{i}_deg"] for i in range(1, 6)], -1))
    euler = np.deg2rad(np.stack([cols["phi_deg"], cols["theta_deg"], cols["psi_deg"]], -1))
    t = cols["t_s"]
    assert np.all(np.diff(t) > 0), "times must increase"
    assert np.all(IRB6.limits.contains(link, tol=1e-9)), "every fulcrum inside the joint limits"
    mfp_rows = np.flatnonzero(kind == "MFP")
    assert len(mfp_rows) == len(task.fulcrums)
    corrected = cols["corrected"].astype(bool)
    worst_path = 0.0
    for i, seg in enumerate(task.segments):
        a, b = mfp_rows[i], mfp_rows[i + 1]
        rows = np.arange(a + 1, b)
        afp = rows[(kind[rows] == "AFP") & ~corrected[rows]]
        if len(afp):
            d = distance_from_ideal(pos[afp], pos[a], pos[b], seg.shape)
            worst_path = max(worst_path, float(d.max()))
            assert d.max() < tol_path, f"segment {i}: AFP {d.max():.3e} m from the ideal path"
    # AIFPs within DP/2 of the chord between their neighbouring MFP/AFP rows.
    main = np.flatnonzero(kind != "AIFP")
    worst_tube = 0.0
    radius = task.generation.dp_m / 2
    for j in range(len(main) - 1):
        a, b = main[j], main[j + 1]
        if b - a <= 1:
            continue  # no AIFPs (next to a corrected fulcrum too: its chord joins the corrected points)
        pts = pos[a + 1:b]
        d = pos[b] - pos[a]
        v = pts - pos[a]
        dd = d @ d
        tpar = v @ d / dd if dd > 0 else np.zeros(len(v))
        dist = np.linalg.norm(v - tpar[:, None] * d, axis=1)
        worst_tube = max(worst_tube, float(dist.max()))
        assert dist.max() <= radius * (1 + 1e-9), f"AIFP {dist.max():.3e} m from its chord > {radius}"
    # Pinocchio: link coordinates reproduce the external coordinates.
    model = IRb6Pinocchio(task.tool)
    T = np.zeros((len(kind), 4, 4))
    T[:, :3, :3] = euler_zyz_to_matrix(euler)
    T[:, :3, 3] = pos
    T[:, 3, 3] = 1
    v = model.verify(link, T)
    assert v.max_position_error_m < tol_pin and v.max_orientation_error_rad < tol_pin
    return {"worst_path": worst_path, "worst_tube": worst_tube, "n": len(kind),
            "pin_pos": v.max_position_error_m, "pin_rot": v.max_orientation_error_rad}


def angle_close(a_deg, b_deg, tol=1e-9) -> bool:
    return abs(math.remainder(a_deg - b_deg, 360.0)) < tol


PAPER_PATH = Path(str(resources.files("irb6_plan") / "data" / "examples" / "paper_example.toml"))
PAPER_TEXT = PAPER_PATH.read_text()
P_EULER = "orientation = { euler = [135.0, 359.0, 0.0] }"
K_EULER = "orientation = { euler = [137.29, 1.0, 180.0] }"


def paper_variant(*replacements: tuple[str, str], name: str = "variant.toml"):
    """The paper's example task with text replacements applied (each must match)."""
    from irb6_plan.task_io import parse_task

    text = PAPER_TEXT
    for old, new in replacements:
        assert old in text, old
        text = text.replace(old, new)
    return parse_task(tomllib.loads(text), name)


def line_task(p0, p1, *, kind="rough", l6=0.0, ori0="{ psi = 0.0 }", ori1="{ psi = 0.0 }", extra="",
              dp=0.001, df=20.0, dt=0.02, t1=1.0, name="line.toml"):
    """A one-segment straight-line task (TOML text parsed), nondefined orientations by default."""
    from irb6_plan.task_io import parse_task

    text = f"""[tool]
l6 = {l6}
lambda6 = 0.16
[generation]
kind = "{kind}"
DP = {dp}
DF = {df}
DFW = 2.0
{extra}
[[fulcrum]]
position = {list(p0)}
T = 0.0
orientation = {ori0}
[[segment]]
shape = "line"
dT = {dt}
[[fulcrum]]
position = {list(p1)}
T = {t1}
orientation = {ori1}
"""
    return parse_task(tomllib.loads(text), name), text


def brute_force_distance(point, lambda6: float, step_deg: float = 3.0) -> float:
    """The smallest distance [m] from ``point`` of the tool point (l6 = 0) over a grid of link
    coordinates inside the limits, refined on a finer grid around the 12 best cells. The tool
    point is written out here from the model (O6 = p5 + λ6·a), not taken from the package."""
    lo, hi = IRB6.limits.lower_array, IRB6.limits.upper_array
    k = 0.095 + lambda6

    def dist(t1, t2, t3, t4):
        r = 0.455 * np.cos(t2) + 0.67 * np.cos(t3) + k * np.cos(t4)
        z = 0.7 - 0.455 * np.sin(t2) - 0.67 * np.sin(t3) - k * np.sin(t4)
        return np.sqrt((np.cos(t1) * r - point[0]) ** 2 + (np.sin(t1) * r - point[1]) ** 2 + (z - point[2]) ** 2)

    g = [np.arange(lo[i], hi[i] + 1e-12, math.radians(step_deg)) for i in range(4)]
    T2, T3, T4 = np.meshgrid(g[1], g[2], g[3], indexing="ij")
    cells = []
    for t1 in g[0]:
        d = dist(t1, T2, T3, T4)
        j = np.unravel_index(np.argmin(d), d.shape)
        cells.append((float(d[j]), (t1, T2[j], T3[j], T4[j])))
    cells.sort(key=lambda c: c[0])
    best = cells[0][0]
    h = math.radians(step_deg)
    for _, c in cells[:12]:
        f = [np.clip(c[i] + np.linspace(-h, h, 21), lo[i], hi[i]) for i in range(4)]
        best = min(best, float(dist(*np.meshgrid(*f, indexing="ij")).min()))
    return best


IRP6P_LINE_BODY = """[tool]
l6 = 0.0
lambda6 = 0.1

[generation]
kind = "rough"
DP = 0.001
DF = 10.0
DFW = 5.0

[[fulcrum]]
position = [0.6, 0.1, 0.9]
T = 0.0
orientation = {{ euler = [9.462322208025617, 90.0, 0.0] }}

[[segment]]
shape = "line"
dT = 0.05

[[fulcrum]]
position = [0.6, 0.2, 0.9]
T = 1.0
orientation = {{ euler = [18.43494882292201, 90.0, 200.0] }}
"""
"""A short line near the home pose that fits both arms: a task file from its [tool] table on,
with doubled braces for str.format (the tests prepend a [robot] table or nothing)."""


def cli(capsys, *argv, stdin=None, monkeypatch=None) -> tuple[int, str, str]:
    """The command line in this process (fast): its exit status, stdout and stderr; ``stdin``
    (with ``monkeypatch``) the text typed."""
    if stdin is not None:
        import io

        monkeypatch.setattr("sys.stdin", io.StringIO(stdin))
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


def one_line_error(rc: int, err: str, *fragments: str) -> None:
    """Exit 2 with one line on stderr, no traceback, holding every fragment."""
    assert rc == 2, err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    for f in fragments:
        assert f in err, (f, err)


def on_each_path(param: str, pure: str, module: str, *, required: bool, missing: str):
    """The body of a fixture that runs a test on the C module ``module`` and on the pure-Python
    code: for the parameter ``pure`` inside ``_native.pure_python(module)``; for the other,
    skipped where IRB6_PLAN_PURE_PYTHON is set, and where the module is not built a failure
    (``required``) or a skip, with the words ``missing``. Use as ``yield from on_each_path(...)``."""
    import pytest

    from irb6_plan import _native

    if param == pure:
        with _native.pure_python(module):
            yield param
        return
    if _native.PURE_PYTHON:
        pytest.skip(f"IRB6_PLAN_PURE_PYTHON is set: irb6_plan.{module} is not in use")
    if not _native.status()[module]:
        if required:
            pytest.fail(missing)
        pytest.skip(missing)
    yield param
