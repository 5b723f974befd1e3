"""The faces: the meshcat scene (offline HTML, rendered by headless Chromium), plots, view."""

import base64
import json
import os
import re
import shutil
import subprocess
import sys
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from irb6_plan import read_trajectory
from irb6_plan.cli import main

PAPER = Path(str(resources.files("irb6_plan") / "data" / "examples" / "paper_example.toml"))
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


def _commands(html: str) -> list[dict]:
    import umsgpack

    blob = re.search(r"var commands = (\[.*?\]);", html, re.S).group(1)
    return [umsgpack.unpackb(base64.b64decode(c)) for c in json.loads(blob)]


def test_html_scene_holds_robot_path_markers_and_animation(tmp_path):
    out = tmp_path / "scene.html"
    assert main(["view", str(PAPER), "--html", str(out)]) == 0
    html = out.read_text()
    assert "MeshCat.Viewer" in html and "<script src=" not in html  # self-contained
    cmds = _commands(html)
    paths = {c.get("path", "") for c in cmds}
    for part in ("/meshcat/irb6/visuals/", "/meshcat/trajectory/ideal_path", "/meshcat/trajectory/MFPs",
                 "/meshcat/trajectory/AFPs", "/meshcat/trajectory/AIFPs", "/meshcat/trajectory/tube/",
                 "/meshcat/trajectory/tool_frame"):
        assert any(part in p for p in paths), part
    anim = [c for c in cmds if c["type"] == "set_animation"]
    assert len(anim) == 1
    tracks = {a["path"] for a in anim[0]["animations"]}
    assert "/meshcat/trajectory/tool_frame" in tracks
    assert sum("/irb6/visuals/" in p for p in tracks) >= 7  # every link moves
    # Real time: 1 s of trajectory at 30 frames a second.
    clip = anim[0]["animations"][0]["clip"]
    times = [k["time"] for k in clip["tracks"][0]["keys"]]
    assert len(times) == 31 and clip["fps"] == pytest.approx(30.0)


def _screenshot(html: Path, png: Path, tmp_path: Path) -> None:
    cmd = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader",
           "--use-angle=swiftshader", "--disable-quic", "--no-first-run", "--disable-background-networking",
           "--disable-component-update", "--disable-sync", f"--user-data-dir={tmp_path / 'chromium'}",
           "--window-size=900,700", "--virtual-time-budget=4000", f"--screenshot={png}", html.as_uri()]
    subprocess.run(cmd, capture_output=True, timeout=120, check=False)
    assert png.exists(), "Chromium wrote no screenshot"


def _orange_pixels(png: Path) -> int:
    from PIL import Image

    with Image.open(png) as im:
        img = np.asarray(im.convert("RGB")).astype(int)
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return int(np.sum((r > 180) & (g > 70) & (g < 190) & (b < 90)))


@pytest.mark.skipif(CHROMIUM is None and not os.environ.get("CI"),
                    reason="headless Chromium not installed (.ci/run installs it; CI fails without it)")
def test_chromium_draws_the_robot(tmp_path):
    assert CHROMIUM, "Chromium is required in CI (Debian package chromium)"
    html, png = tmp_path / "scene.html", tmp_path / "shot.png"
    assert main(["view", str(PAPER), "--html", str(html), "--no-animation"]) == 0
    _screenshot(html, png, tmp_path)
    drawn = _orange_pixels(png)
    assert drawn > 2000, f"only {drawn} robot-coloured pixels: the arm is not drawn"
    # The control: the same page without the robot's commands shows no robot colour.
    text = html.read_text()
    cmds = json.loads(re.search(r"var commands = (\[.*?\]);", text, re.S).group(1))
    keep = [c for c, d in zip(cmds, _commands(text), strict=True) if "/irb6/" not in d.get("path", "")]
    empty = tmp_path / "empty.html"
    empty.write_text(text.replace(json.dumps(cmds), json.dumps(keep)))
    png2 = tmp_path / "empty.png"
    _screenshot(empty, png2, tmp_path)
    assert _orange_pixels(png2) < drawn / 20


def test_view_pose_and_errors(tmp_path, capsys):
    out = tmp_path / "pose.html"
    assert main(["view", "--pose", "0,-90,0,0,0", "--html", str(out)]) == 0
    cmds = _commands(out.read_text())
    assert not any(c["type"] == "set_animation" for c in cmds)
    page = _page(out.read_text())
    assert page["view"] == "arm" and len(page["readout"]["t_s"]) == 1  # a pose has no path to frame
    assert page["readout"]["link_deg"][0] == pytest.approx([0, -90, 0, 0, 0])
    capsys.readouterr()
    assert main(["view", "--pose", "0,-90,0", "--html", str(out)]) == 2
    assert "give five" in capsys.readouterr().err
    assert main(["view", "nothing.txt", "--html", str(out)]) == 2
    assert main(["view", "missing.csv", "--html", str(out)]) == 2
    capsys.readouterr()
    assert main(["view", str(PAPER), "--dp", "-1", "--html", str(out)]) == 2
    assert "--dp -1.0: the tube diameter must be a finite number > 0" in capsys.readouterr().err
    assert main(["view", str(PAPER), "--html", str(tmp_path / "scene.txt")]) == 2
    assert "unknown format '.txt'; use .html or .htm" in capsys.readouterr().err


def test_view_of_a_csv_takes_the_tool_from_its_sidecar(tmp_path, capsys):
    """The tool comes from the task the sidecar carries, exactly (it was recovered from the rows
    by a median fit before, and a CSV without its sidecar was shown with that guess: now it is
    refused, naming the sidecar)."""
    from irb6_plan.viewer import SceneData

    csv = tmp_path / "t.csv"
    mixed = PAPER.parent / "mixed_rough.toml"
    assert main(["plan", str(mixed), "-o", str(csv), "-q"]) == 0
    data = SceneData.from_trajectory(read_trajectory(csv))
    assert (data.tool.l6, data.tool.lambda6) == (0.05, 0.12)
    assert main(["view", str(csv), "--dp", "0.001", "--html", str(tmp_path / "v.html")]) == 0
    (tmp_path / "t.csv.meta.json").unlink()
    capsys.readouterr()
    assert main(["view", str(csv), "--dp", "0.001", "--html", str(tmp_path / "w.html")]) == 2
    assert "t.csv.meta.json is missing" in capsys.readouterr().err
    assert not (tmp_path / "w.html").exists()


def test_plot_writes_the_figure_sheet(tmp_path, capsys):
    png = tmp_path / "fig.png"
    assert main(["plot", str(PAPER), "-o", str(png)]) == 0
    from PIL import Image

    with Image.open(png) as im:
        w, h = im.size
    assert w > 800 and h > 1500
    csv = tmp_path / "t.csv"
    assert main(["plan", str(PAPER), "-o", str(csv), "-q"]) == 0
    assert main(["plot", str(csv), "-o", str(tmp_path / "fig.svg"), "--dp", "0.0002", "-q"]) == 0
    assert "Figure 8" in (tmp_path / "fig.svg").read_text()
    capsys.readouterr()
    assert main(["plot", str(csv), "-o", str(tmp_path / "fig.bmp")]) == 2
    assert "unknown format '.bmp'" in capsys.readouterr().err


def test_plot_panels_from_columns():
    from irb6_plan.plan2 import plan
    from irb6_plan.plots import plot_columns
    from irb6_plan.task_io import load_task

    traj = plan(load_task(PAPER))
    fig = plot_columns(traj.columns(), 0.0002)
    titles = [ax.get_title() for ax in fig.axes]
    assert any("Figure 7a" in t for t in titles) and any("Figure 7b" in t for t in titles)
    assert any("Figure 8" in t for t in titles)
    assert sorted(ax.get_label() for ax in fig.axes) == sorted(
        ["position", "deviation", "orientation", "actuators", "distance", "sigma"] + [f"link{i}" for i in range(1, 6)])
    # The Θ'5 window jump is shaded on the singular-value panel, the roll-vertical fulcrums barred.
    sigma = _axis(fig, "sigma")
    assert len(sigma.patches) > 0
    assert any(c.get_label() == "singular: roll vertical" for c in sigma.collections)


def test_live_view_serves_and_stops(tmp_path):
    r = subprocess.run([sys.executable, "-m", "irb6_plan.cli", "view", "--pose", "0,-90,0,0,0",
                        "--seconds", "0.5"], capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "meshcat scene at http://127.0.0.1:" in r.stdout


def test_align_takes_the_axis_onto_the_direction():
    from irb6_plan.viewer import _align

    rng = np.random.default_rng(2)
    for axis in (np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.0, 1.0])):
        for d in list(rng.normal(size=(20, 3))) + [-axis, axis]:
            d = d / np.linalg.norm(d)
            R = _align(axis, d)
            assert R @ axis == pytest.approx(d, abs=1e-12)
            assert R.T @ R == pytest.approx(np.eye(3), abs=1e-12) and np.linalg.det(R) == pytest.approx(1.0)


def test_view_animates_setpoints_in_real_time(tmp_path):
    """The paper's example timed to its fastest (8.684 s, the roll turning 27253° of motor at
    its limits): the scene animates every servo sample at its own time, 30 frames a second."""
    sp = tmp_path / "sp.csv"
    assert main(["servo", str(PAPER), "-o", str(sp), "--timing", "fastest", "-q"]) == 0
    from irb6_plan.trajectory_io import read_csv

    duration = float(read_csv(sp)["t_s"][-1])
    out = tmp_path / "sp.html"
    assert main(["view", str(sp), "--dp", "0.0002", "--html", str(out)]) == 0
    cmds = _commands(out.read_text())
    assert any("/meshcat/trajectory/SETPOINTs" in c.get("path", "") for c in cmds)
    anim = [c for c in cmds if c["type"] == "set_animation"][0]
    times = [k["time"] for k in anim["animations"][0]["clip"]["tracks"][0]["keys"]]
    assert duration > 5.0
    assert len(times) == int(np.ceil(duration * 30)) + 1
    page = _page(out.read_text())
    labels = [item["label"] for item in page["legend"]]
    assert any(label.startswith("SETPOINT") for label in labels) and "setpoint path" in labels
    assert not any(label.startswith(("MFP", "AFP", "AIFP")) for label in labels)
    assert len(page["readout"]["t_s"]) == len(times)


PATH_NODES = ("/trajectory/ideal_path", "/trajectory/tube", "/trajectory/MFP", "/trajectory/AFPs",
              "/trajectory/AIFPs")
PATH_SPAN = 0.35
"""The path's drawn pixels span at least this share of the frame's width or height (measured:
0.49 of the width; a camera framing the whole arm draws the paper's 5 cm line 0.013 wide)."""
PATH_PIXELS = 0.004
"""... and cover at least this share of the frame's pixels (measured 0.012; a whole-arm camera 0.00007)."""


def _page(html: str) -> dict:
    return json.loads(re.search(r"var IRB6_PAGE = (\{.*?\});\n", html, re.S).group(1))


def _without_path(text: str) -> str:
    cmds = json.loads(re.search(r"var commands = (\[.*?\]);", text, re.S).group(1))
    keep = [c for c, d in zip(cmds, _commands(text), strict=True)
            if not any(n in d.get("path", "") for n in PATH_NODES)]
    return text.replace(json.dumps(cmds), json.dumps(keep))


def _path_pixels(full: Path, bare: Path) -> tuple[float, float]:
    """(span, share) of the pixels that differ between a page and the same page without the
    path's commands: the largest side of their bounding box as a share of the frame's side,
    and their count as a share of the frame."""
    from PIL import Image

    a, b = (np.asarray(Image.open(p).convert("RGB")).astype(int) for p in (full, bare))
    diff = np.abs(a - b).sum(-1) > 30
    ys, xs = np.nonzero(diff)
    if len(xs) == 0:
        return 0.0, 0.0
    span = max((np.ptp(xs) + 1) / diff.shape[1], (np.ptp(ys) + 1) / diff.shape[0])
    return float(span), float(diff.mean())


@pytest.mark.skipif(CHROMIUM is None and not os.environ.get("CI"),
                    reason="headless Chromium not installed (.ci/run installs it; CI fails without it)")
def test_chromium_frames_the_path_and_zooms_out_to_the_arm(tmp_path):
    """The paper's 5 cm line fills the path view (the default); '#arm' (the page's key A and its
    button call the same view) zooms out until the path is small again and the arm is whole."""
    assert CHROMIUM, "Chromium is required in CI (Debian package chromium)"
    html = tmp_path / "scene.html"
    assert main(["view", str(PAPER), "--html", str(html), "--no-animation"]) == 0
    bare = tmp_path / "bare.html"
    bare.write_text(_without_path(html.read_text()))
    shots = {}
    for view in ("", "#arm"):
        for name, page in (("full", html), ("bare", bare)):
            png = tmp_path / f"{name}{view.strip('#')}.png"
            _screenshot_uri(page.as_uri() + view, png, tmp_path)
            shots[name, view] = png
    span, share = _path_pixels(shots["full", ""], shots["bare", ""])
    assert span > PATH_SPAN and share > PATH_PIXELS, f"path view: span {span:.3f}, pixels {share:.5f}"
    arm_span, arm_share = _path_pixels(shots["full", "#arm"], shots["bare", "#arm"])
    assert 0 < arm_span < span / 4, f"whole-arm view: span {arm_span:.3f} (path view {span:.3f})"
    assert _orange_pixels(shots["full", "#arm"]) > 2000  # the arm is in the whole-arm view


def _screenshot_uri(uri: str, png: Path, tmp_path: Path) -> None:
    cmd = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader",
           "--use-angle=swiftshader", "--disable-quic", "--no-first-run", "--disable-background-networking",
           "--disable-component-update", "--disable-sync", f"--user-data-dir={tmp_path / 'chromium'}",
           "--window-size=900,700", "--virtual-time-budget=4000", f"--screenshot={png}", uri]
    subprocess.run(cmd, capture_output=True, timeout=120, check=False)
    assert png.exists(), "Chromium wrote no screenshot"


def test_page_has_legend_views_and_readout_matching_the_animation(tmp_path):
    from irb6_plan.pinocchio_model import IRb6Pinocchio
    from irb6_plan.plan2 import plan
    from irb6_plan.task_io import load_task

    out = tmp_path / "scene.html"
    assert main(["view", str(PAPER), "--html", str(out)]) == 0
    text = out.read_text()
    page = _page(text)
    labels = " | ".join(item["label"] for item in page["legend"])
    for word in ("MFP", "AFP", "AIFP", "ideal path", "tube: DP = 0.2 mm", "tool frame"):
        assert word in labels
    assert "SETPOINT" not in labels
    assert 'id="irb6-legend"' in text and "frame the path [P]" in text and "whole arm [A]" in text
    assert page["view"] == "path" and set(page["views"]) == {"path", "arm"}
    # The readout has one row per animation frame: the clip's keys are frame numbers at the
    # clip's fps, and the page takes the row round(clip time [s] · rate).
    r = page["readout"]
    anim = [c for c in _commands(text) if c["type"] == "set_animation"][0]
    track = [a for a in anim["animations"] if a["path"] == "/meshcat/trajectory/tool_frame"][0]
    keys = [t for t in track["clip"]["tracks"] if t["name"] == ".position"][0]["keys"]
    assert len(r["t_s"]) == len(keys) == 31 and r["rate_hz"] == pytest.approx(30.0)
    assert [k["time"] for k in keys] == pytest.approx(range(31)) and track["clip"]["fps"] == r["rate_hz"]
    # Each row's tool point is the tool frame's position in the animation at that frame.
    pos = np.array([k["value"] for k in keys])
    assert np.array(r["position_m"]) == pytest.approx(pos, abs=2e-6)
    traj = plan(load_task(PAPER))
    th = np.deg2rad(np.array(r["link_deg"]))
    sig = IRb6Pinocchio(traj.task.tool).singularity(th).sigma_min
    assert np.array(r["sigma_min"]) == pytest.approx(sig, abs=2e-6)
    from irb6_plan import to_actuators

    assert np.array(r["actuator_deg"]) == pytest.approx(np.rad2deg(to_actuators(th)), rel=1e-5)
    assert r["t0_s"] == 0.0 and r["t_s"][-1] == pytest.approx(1.0)
    assert any("roll_vertical" in s for s in r["singular"])  # the example passes Θ'4 = −90°


@pytest.mark.skipif(CHROMIUM is None and not os.environ.get("CI"),
                    reason="headless Chromium not installed (.ci/run installs it; CI fails without it)")
def test_chromium_readout_follows_the_animation_clock(tmp_path):
    """In the browser the readout's div is rewritten from meshcat's animation clock: it leaves
    frame 0 while the animation plays, and after scrubbing to 0.5 s (meshcat's own seek, as
    its time slider does) it shows frame 15 of 31 with that frame's values. (Headless Chromium's
    virtual time runs requestAnimationFrame rarely, so the test calls the loop's step itself
    after scrubbing.)"""
    assert CHROMIUM, "Chromium is required in CI (Debian package chromium)"
    out = tmp_path / "scene.html"
    assert main(["view", str(PAPER), "--html", str(out)]) == 0
    text = out.read_text()
    scrub = ("<script>setTimeout(function () { viewer.animator.pause(); viewer.animator.seek(0.5); "
             "irb6Readout(); }, 1500);</script>")  # the page's rAF loop calls irb6Readout too
    page = tmp_path / "scrub.html"
    page.write_text(text.replace("</body>", scrub + "\n</body>"))
    cmd = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader",
           "--use-angle=swiftshader", "--no-first-run", f"--user-data-dir={tmp_path / 'chromium'}",
           "--window-size=900,700", "--virtual-time-budget=6000", "--dump-dom", page.as_uri()]
    dom = subprocess.run(cmd, capture_output=True, text=True, timeout=120, check=False).stdout
    m = re.search(r'<div id="irb6-readout"[^>]*data-frame="(\d+)"[^>]*data-shown="(\d+)"[^>]*>(.*?)</div>',
                  dom, re.S)
    assert m, "no readout in the page"
    frame, shown, shown_text = int(m.group(1)), int(m.group(2)), m.group(3)
    assert frame == 15 and shown >= 3, f"frame {frame}, {shown} updates"
    r = _page(text)["readout"]
    assert "0.500 s   (frame 16 of 31)" in shown_text
    assert f"{r['sigma_min'][15]:.4f}" in shown_text and f"{r['link_deg'][15][0]:.2f}" in shown_text


def _columns(n: int = 40, singular: str = "", sigma=None) -> dict:
    """Columns of a made-up straight trajectory, as read_csv returns them."""
    t = np.linspace(0.0, 1.0, n)
    kind = np.array(["MFP"] + ["AFP" if i % 2 else "AIFP" for i in range(1, n - 1)] + ["MFP"])
    cols = {"t_s": t, "kind": kind, "x_m": -0.6 - 0.05 * t, "y_m": np.full(n, 0.6), "z_m": np.ones(n)}
    cols.update({"ideal_x_m": cols["x_m"] - 1e-5 * np.sin(7 * t), "ideal_y_m": cols["y_m"] + 2e-5,
                 "ideal_z_m": cols["z_m"].copy()})
    for i, name in enumerate(("phi_deg", "theta_deg", "psi_deg")):
        cols[name] = np.full(n, 10.0 * i)
    for i in range(1, 6):
        cols[f"link{i}_deg"] = np.full(n, [135.0, -54.0, 29.0, -91.0, 0.0][i - 1]) + t
        cols[f"act{i}_deg"] = 100.0 * cols[f"link{i}_deg"]
    cols["path_distance_m"] = np.zeros(n)
    cols["tube_distance_m"] = np.full(n, 1e-8)
    cols["sigma_min"] = np.full(n, 0.32154717) + 1e-10 * np.arange(n) if sigma is None else sigma
    cols["singular_states"] = np.full(n, singular)
    return cols


def _axis(fig, name: str):
    return [ax for ax in fig.axes if ax.get_label() == name][0]


def test_plot_link_coordinates_in_their_limit_bands():
    from irb6_plan.params import IRB6
    from irb6_plan.plots import plot_columns

    cols = _columns()
    fig = plot_columns(cols, 0.0002)
    for i in range(5):
        ax = _axis(fig, f"link{i + 1}")
        lo, hi = np.rad2deg(IRB6.limits.lower_array[i]), np.rad2deg(IRB6.limits.upper_array[i])
        assert len(ax.patches) == 1  # the band
        ys = [float(np.asarray(line.get_ydata())[0]) for line in ax.lines]
        assert ys[:2] == pytest.approx([lo, hi])  # the limit lines
        assert np.asarray(ax.lines[2].get_ydata()) == pytest.approx(cols[f"link{i + 1}_deg"])
        bottom, top = ax.get_ylim()
        assert bottom < lo and top > hi  # the whole band is in view
        assert "nearest limit" in ax.get_title()
    assert ": 1° from its nearest limit" in _axis(fig, "link4").get_title()  # Θ'4 = −91° beside −92°


def test_plot_deviation_from_the_ideal_path_per_axis():
    from irb6_plan.plots import plot_columns

    cols = _columns()
    ax = _axis(plot_columns(cols, 0.0002), "deviation")
    dx, dy, dz = (np.asarray(line.get_ydata()) for line in ax.lines[:3])
    assert dx == pytest.approx(1e3 * 1e-5 * np.sin(7 * cols["t_s"]))  # mm
    assert dy == pytest.approx(np.full(len(dy), -2e-2)) and dz == pytest.approx(0.0)
    assert [line.get_label() for line in ax.lines[:3]] == ["Δx", "Δy", "Δz"]
    assert [float(np.asarray(line.get_ydata())[0]) for line in ax.lines[3:]] == pytest.approx([-0.1, 0.1])
    # A file without the ideal columns still plots, and says why the panel is empty.
    old = {k: v for k, v in cols.items() if not k.startswith("ideal_")}
    ax = _axis(plot_columns(old), "deviation")
    assert not ax.lines and "no ideal_x_m" in ax.texts[0].get_text()


def test_plot_sigma_has_no_offset_and_singular_marks_leave_the_curve_visible():
    from irb6_plan.plots import STATE_BAR, plot_columns

    fig = plot_columns(_columns(200, singular="roll_vertical"))  # every fulcrum singular
    fig.canvas.draw()
    ax = _axis(fig, "sigma")
    assert ax.yaxis.get_offset_text().get_text() == ""  # was "1e-10+3.2154717e-1"
    assert ax.get_ylim()[0] == 0.0
    labels = [t.get_text() for t in ax.get_yticklabels()]
    assert all("e" not in t for t in labels), labels
    assert not [c for c in ax.collections if c.get_offsets().shape[0] > 1]  # no scatter over the curve
    bars = [c for c in ax.collections if c.get_label() == "singular: roll vertical"]
    assert len(bars) == 1
    to_axes = bars[0].get_transform() - ax.transAxes
    box = bars[0].get_paths()[0].transformed(to_axes).get_extents()
    # One strip along the bottom over the whole span, not a marker per fulcrum.
    assert box.height <= STATE_BAR + 1e-9 and box.y0 >= 0.0 and box.width > 0.85
    assert ax.lines[0].get_visible() and len(ax.lines[0].get_ydata()) == 200


def test_plots_leave_the_matplotlib_backend_alone(tmp_path):
    code = ("import matplotlib; matplotlib.use('svg'); import irb6_plan.plots as p, sys; "
            "sys.path.insert(0, %r); from test_faces import _columns; p.plot_columns(_columns()); "
            "print(matplotlib.get_backend())" % str(Path(__file__).parent))
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "svg"


def test_pose_readout_batches_and_formats():
    from irb6_plan import Tool, forward_kinematics, singular_states, to_actuators
    from irb6_plan.kinematics import SingularState
    from irb6_plan.viewer import format_readout, pose_readout

    tool = Tool(0.05, 0.12)
    th = np.deg2rad([[0.0, -90.0, 0.0, 0.0, 0.0], [10.0, -60.0, 20.0, 90.0, 45.0]])
    r = pose_readout(th, tool)
    assert r["position_m"] == pytest.approx(forward_kinematics(th, tool)[:, :3, 3])
    assert r["actuator_deg"] == pytest.approx(np.rad2deg(to_actuators(th)))
    assert r["sigma_min"].shape == (2,) and np.all(r["sigma_min"] > 0.1)
    assert r["singular"] == [SingularState.describe(f) for f in singular_states(th)] and r["singular"][1]
    one = pose_readout(th[1], tool)
    assert one["link_deg"] == pytest.approx([10.0, -60.0, 20.0, 90.0, 45.0]) and one["sigma_min"].shape == ()
    text = format_readout(one)
    assert "σ_min of the 6x5 tool Jacobian" in text and "roll_vertical" in text and "-0.00" not in text
