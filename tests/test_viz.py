"""The meshcat viewer, tested for real: a meshcat server on loopback and headless Chromium.

The screenshots are checked on their pixels: enough pixels of the skeleton's orange
(:data:`catenary_pin.viz.ROBOT_COLOR`) inside the box where the camera projects the robot's nodes,
and few outside it. Chromium is Debian's ``chromium`` package (``apt-get install -y chromium``);
without it the browser tests are skipped.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
CHROMIUM = shutil.which("chromium")
NO_CHROMIUM = "headless Chromium not installed (Debian: apt-get install -y chromium)"
W, H = 800, 600


def test_import_does_not_load_meshcat():
    code = ("import catenary_pin, catenary_pin.track, catenary_pin.viz.viewer, sys; "
            "assert 'meshcat' not in sys.modules, 'meshcat imported'")
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT, timeout=60)


def screenshot(url: str, out: Path, budget_ms: int = 1500) -> np.ndarray:
    """RGB array of ``url`` rendered by headless Chromium (software WebGL) at W x H."""
    from PIL import Image

    with tempfile.TemporaryDirectory() as profile:
        cmd = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
               "--no-first-run", "--disable-background-networking",
               "--disable-component-update", "--disable-sync", f"--user-data-dir={profile}",
               "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
               f"--window-size={W},{H}", f"--virtual-time-budget={budget_ms}",
               "--hide-scrollbars", f"--screenshot={out}", url]
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert out.is_file(), f"no screenshot (rc {proc.returncode}): {proc.stderr[-2000:]}"
    return np.asarray(Image.open(out).convert("RGB")).astype(int)


def orange_mask(img: np.ndarray) -> np.ndarray:
    """Pixels of the skeleton's orange (0xff8000 shaded by the lights, or seen through the
    translucent URDF visuals): red high, green about half of red, blue low."""
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return (r > 150) & (r - b > 90) & (g > 0.3 * r) & (g < 0.8 * r)


def expected_box(points, camera, margin: int = 40) -> tuple[int, int, int, int]:
    from catenary_pin.viz.viewer import project

    uv = project(points, camera, W, H)
    assert np.all(np.isfinite(uv)), "robot behind the camera"
    (u0, v0), (u1, v1) = uv.min(axis=0), uv.max(axis=0)
    return (max(0, int(u0) - margin), max(0, int(v0) - margin),
            min(W, int(u1) + margin), min(H, int(v1) + margin))


def check_robot_pixels(img, box, minimum: int) -> tuple[int, int]:
    mask = orange_mask(img)
    u0, v0, u1, v1 = box
    inside = int(mask[v0:v1, u0:u1].sum())
    total = int(mask.sum())
    assert img.shape[:2] == (H, W)
    assert img.reshape(-1, 3).std(axis=0).max() > 5, "empty canvas"
    assert inside >= minimum, f"only {inside} robot-coloured pixels in {box} (total {total})"
    assert inside >= 0.9 * total, f"robot pixels outside the expected box: {total - inside}"
    return inside, total


@pytest.fixture(scope="module")
def ellipse():
    from catenary_pin.track import run_scenario

    return run_scenario("ellipse", samples=12)


@pytest.mark.skipif(CHROMIUM is None, reason=NO_CHROMIUM)
def test_server_viewer_screenshot(tmp_path):
    import catenary_pin as cp
    from catenary_pin.viz.viewer import Viewer

    robot = cp.load_robot("pa10")
    q = robot.configuration(np.array([0.3, 0.7, 0.0, 1.2, 0.0, 0.6, 0.0]))
    with Viewer() as v:
        assert v.started_server
        url = v.url()
        assert url.startswith("http://127.0.0.1:"), url
        nodes = v.show(robot, q, field=[0.0, 0.0, -1.0])
        img = screenshot(url, tmp_path / "server.png")
    shutil.copy(tmp_path / "server.png", Path(tempfile.gettempdir()) / "catenary_viz_server.png")
    inside, total = check_robot_pixels(img, expected_box(nodes, v.camera), minimum=1500)
    print(f"server screenshot: {inside} robot pixels in the expected box, {total} in all")


@pytest.mark.skipif(CHROMIUM is None, reason=NO_CHROMIUM)
def test_exported_html_screenshot(tmp_path, ellipse):
    from catenary_pin.viz.viewer import Viewer, _result_points, export_html

    out = export_html(ellipse, tmp_path / "ellipse.html")
    assert out.is_file() and not list(tmp_path.glob(".*.tmp"))
    html = out.read_text(encoding="utf-8")
    assert html.count("viewer.handle_command_bytearray") == 1
    img = screenshot(out.as_uri(), tmp_path / "html.png")
    shutil.copy(tmp_path / "html.png", Path(tempfile.gettempdir()) / "catenary_viz_html.png")
    cam = Viewer(record=True).frame(_result_points(ellipse))  # the camera export_html used
    nodes = np.vstack([s["nodes"] for s in ellipse.steps])
    inside, total = check_robot_pixels(img, expected_box(nodes, cam), minimum=800)
    print(f"html screenshot: {inside} robot pixels in the expected box, {total} in all")


def test_cli_html_is_self_contained(tmp_path):
    out = tmp_path / "out.html"
    proc = subprocess.run(
        [sys.executable, "-m", "catenary_pin.track", "ellipse", "--samples", "12", "--quiet",
         "--html", str(out)], capture_output=True, text=True, cwd=tmp_path, timeout=120,
        env={**os.environ, "CATENARY_MESHCAT_URL": ""})
    assert proc.returncode == 0, proc.stderr
    html = out.read_text(encoding="utf-8")
    assert html.startswith("<!DOCTYPE html>") and "MeshCat.Viewer" in html
    assert len(html) > 500_000  # meshcat's viewer inlined
    assert not re.search(r"<script[^>]*\bsrc\s*=", html, re.I), "external script"
    assert not re.search(r"<link[^>]*\bhref\s*=", html, re.I), "external stylesheet"
    hosts = set(re.findall(r"https?://([A-Za-z0-9.-]+)", html))
    assert hosts <= {"www.w3.org"}, f"network URLs in the page: {sorted(hosts)}"  # XML namespaces


def test_cli_viz_connects_and_returns(tmp_path):
    """--viz with stdin not a terminal: prints the URL, sends the scene and returns."""
    from catenary_pin.viz.viewer import Viewer

    with Viewer() as server:
        proc = subprocess.run(
            [sys.executable, "-m", "catenary_pin.track", "ellipse", "--samples", "6",
             "--quiet", "--viz", "--zmq-url", server.zmq_url], capture_output=True, text=True,
            cwd=tmp_path, timeout=120, stdin=subprocess.DEVNULL)
        assert proc.returncode == 0, proc.stderr
        assert f"meshcat viewer: {server.url()}" in proc.stdout
        scene = server.static_html()
    assert len(scene) > len(Viewer(record=True).static_html()) + 10_000  # scene and animation


def test_delta_and_planar_scenes():
    from catenary_pin.track import available_scenarios, run_scenario
    from catenary_pin.viz.viewer import Viewer

    delta = run_scenario("delta", n=2)
    v = Viewer(record=True)
    v.show_result(delta, ghosts=3)
    assert any(p.startswith("robot/platform") for p in v._created)
    if "planar" in available_scenarios():
        planar = run_scenario("planar", moves=["N", "E"])
        w = Viewer(record=True)
        w.show_result(planar)
        assert any(p.startswith("obstacles/") for p in w._created)
        assert any(p.startswith("halfspaces/") for p in w._created)


def _local_addresses() -> list[str]:
    """This machine's non-loopback IPv4 addresses (from the routing table, no network needed)."""
    import socket

    out = []
    try:
        names = socket.getaddrinfo(socket.gethostname(), None, socket.AF_INET)
        out = [a[4][0] for a in names if not a[4][0].startswith("127.")]
    except OSError:
        pass
    with __import__("contextlib").suppress(OSError):
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.connect(("10.255.255.255", 1))  # no packet is sent: this only picks a source address
        out.append(s.getsockname()[0])
        s.close()
    return sorted({a for a in out if not a.startswith("127.")})


def test_started_server_listens_on_loopback_only():
    """meshcat's own server listens on every interface; ours only where its URL says."""
    import socket
    from urllib.parse import urlparse

    from catenary_pin.viz.viewer import Viewer

    with Viewer() as v:
        web = urlparse(v.url())
        zmq = urlparse(v.zmq_url)
        assert web.hostname == zmq.hostname == "127.0.0.1"
        for port in (web.port, zmq.port):
            with socket.create_connection(("127.0.0.1", port), timeout=2):
                pass
            for addr in _local_addresses():
                with pytest.raises(OSError):
                    socket.create_connection((addr, port), timeout=2).close()


def test_no_server_at_zmq_url_is_a_quick_error():
    import time

    from catenary_pin import CatenaryError
    from catenary_pin.viz.server import ViewerConnectionError
    from catenary_pin.viz.viewer import Viewer

    t0 = time.monotonic()
    with pytest.raises(ViewerConnectionError, match="no meshcat server answers"):
        Viewer("tcp://127.0.0.1:1", timeout=1.0)
    assert time.monotonic() - t0 < 30
    assert issubclass(ViewerConnectionError, CatenaryError)


def test_cli_viz_without_server_exits_2_with_one_line(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "catenary_pin.track", "ellipse", "--samples", "6", "--quiet",
         "--viz", "--zmq-url", "tcp://127.0.0.1:1"], capture_output=True, text=True,
        cwd=tmp_path, timeout=120, stdin=subprocess.DEVNULL)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "no meshcat server answers" in lines[0], proc.stderr
    assert "Traceback" not in proc.stderr


def _three_decompose_compose(M: np.ndarray) -> np.ndarray:
    """What three.js makes of a matrix sent by ``set_transform``: ``Matrix4.decompose`` into
    position, quaternion and scale (a negative determinant flips the x scale), then the object's
    matrix composed back from them."""
    from scipy.spatial.transform import Rotation

    s = np.linalg.norm(M[:3, :3], axis=0)
    if np.linalg.det(M[:3, :3]) < 0:
        s[0] = -s[0]
    R = Rotation.from_matrix(M[:3, :3] / s).as_matrix()  # the quaternion's rotation
    out = np.eye(4)
    out[:3, :3] = R @ np.diag(s)
    out[:3, 3] = M[:3, 3]
    return out


def _grid_helper_vertices(size: float = 20.0, divisions: int = 40) -> np.ndarray:
    """The line end points of three.js ``GridHelper(size, divisions)`` (meshcat's grid): the
    local x-z plane, y = 0."""
    h = size / 2
    k = np.linspace(-h, h, divisions + 1)
    ends = [(a, 0.0, c) for c in k for a in (-h, h)] + [(c, 0.0, a) for c in k for a in (-h, h)]
    return np.array(ends)


def _drawn_grid(tree) -> np.ndarray:
    """The grid's line end points where the page draws them, in the robot's world coordinates
    (the scene under /meshcat/catenary is shifted to the origin; the grid is not under it)."""
    import umsgpack

    node = tree["Grid"]
    # meshcat's page: the GridHelper, turned a quarter turn about x, at /Grid/<object> (its
    # set_object appends "<object>"); a transform sent to /Grid places the group above it.
    turn = np.eye(4)
    turn[:3, :3] = [[1, 0, 0], [0, 0, -1], [0, 1, 0]]
    M = turn
    if node.transform is not None:
        sent = np.array(umsgpack.unpackb(node.transform)["matrix"]).reshape(4, 4).T
        M = _three_decompose_compose(sent) @ turn
    scene = np.array(umsgpack.unpackb(tree["meshcat"]["catenary"].transform)["matrix"]
                     ).reshape(4, 4).T
    V = _grid_helper_vertices()
    page = V @ M[:3, :3].T + M[:3, 3]
    return page - scene[:3, 3]  # the scene's shift undone


@pytest.mark.parametrize("robot_name", ["pa10", "cart9"])
def test_floor_grid_is_under_the_robot(robot_name):
    """The grid lies on the floor where the robot stands, as meshcat draws it: three.js's
    GridHelper (lines in its local x-z plane) under the transform sent to /Grid, which replaces
    meshcat's own quarter turn (a transform without the turn once drew the grid as a vertical
    wall through the arm). Every line end point is on the plane z = root height, the grid spans
    the robot's footprint around its root, and every node of every step is above it."""
    import catenary_pin as cp
    from catenary_pin.track import run_scenario
    from catenary_pin.viz.viewer import Viewer

    # a tracking run's scene (show_result) and a robot drawn on its own (show)
    result = run_scenario("ellipse", samples=12) if robot_name == "pa10" else None
    if result is None:
        robot = cp.load_robot(robot_name)
        v = Viewer(record=True)
        q = robot.neutral()
        v.show(robot, q)
        nodes = [robot.nodes(q)]
    else:
        v = Viewer(record=True)
        v.show_result(result)
        nodes = [np.asarray(s["nodes"]) for s in result.steps]
    pts = _drawn_grid(v.vis.window.tree)
    root_z = 0.0  # both robots' root links stand on the world's z = 0
    np.testing.assert_allclose(pts[:, 2], root_z, atol=1e-9)
    span = pts[:, :2].max(axis=0) - pts[:, :2].min(axis=0)
    every = np.vstack(nodes)
    footprint = every[:, :2].max(axis=0) - every[:, :2].min(axis=0)
    assert np.all(span >= footprint), (span, footprint)
    centre = (pts[:, :2].max(axis=0) + pts[:, :2].min(axis=0)) / 2
    np.testing.assert_allclose(centre, [0.0, 0.0], atol=1e-9)  # the root's x, y
    assert every[:, 2].min() >= root_z - 1e-9


def test_floor_grid_test_reads_what_meshcat_draws():
    """The drawn-grid reading above fails on the transform this project once sent (the
    helper's quarter turn sent again to /Grid): the page drew the grid standing up, as a fan
    of lines beside the arm (seen on the exported pages' pixels)."""
    from catenary_pin.viz.viewer import GRID_TURN, Viewer

    v = Viewer(record=True)
    turned = np.eye(4)
    turned[:3, :3] = GRID_TURN
    v.vis["/Grid"].set_transform(turned)
    v.vis["catenary"].set_transform(np.eye(4))
    pts = _drawn_grid(v.vis.window.tree)
    assert np.ptp(pts[:, 2]) == pytest.approx(20.0)  # a vertical plane, 20 m tall


def test_urdf_meshes_are_drawn():
    """A URDF with visual meshes (example-robot-data's Panda: package:// URIs under its share
    folder) is drawn with them: one mesh object per visual geometry, none skipped with a
    warning (issue 24)."""
    import warnings

    import pinocchio as pin
    import umsgpack

    import catenary_pin as cp
    from catenary_pin.robots.model import example_robot_data_dir
    from catenary_pin.viz.viewer import Viewer

    if example_robot_data_dir() is None:
        pytest.skip("example-robot-data is not installed (its wheel holds the Panda's meshes)")
    robot = cp.load_robot("panda")
    v = Viewer(record=True)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # "URDF visuals not loaded" would fail the test
        v.show(robot, robot.neutral())
    pv = v._pin_viz["robot"]
    assert pv is not None and pv.visual_model.ngeoms >= 8
    tree = v.vis.window.tree
    meshes = 0
    for go in pv.visual_model.geometryObjects:
        node = tree["meshcat"]["catenary"]  # node names are robot/urdf/visuals/...
        for part in pv.getViewerNodeName(go, pin.GeometryType.VISUAL).split("/"):
            node = node[part]
        assert node.object is not None, go.name
        obj = umsgpack.unpackb(node.object)["object"]  # the set_object command's object
        if obj["object"]["type"] == "_meshfile_object":  # a .dae or .obj file, sent whole
            meshes += len(obj["object"]["data"]) > 1000
        else:
            kinds = {g["type"] for g in obj["geometries"]}
            meshes += bool(kinds & {"_meshfile_geometry", "BufferGeometry"})
    assert meshes == pv.visual_model.ngeoms


@pytest.mark.skipif(CHROMIUM is None, reason=NO_CHROMIUM)
def test_the_shelf_page_keeps_the_robot_in_view(tmp_path, monkeypatch):
    """Issue 24: from the viewer's usual diagonal the shelf's side wall hides part of the arm;
    the exported page looks from a direction where no wall is in the way. Checked on the
    pixels: more of the robot's orange shows than from the old diagonal, and the sight lines
    from the camera the page uses reach every drawn node."""
    from catenary_pin.obstacles.shapes import obstacle_from_dict
    from catenary_pin.track import run_scenario
    from catenary_pin.viz import view
    from catenary_pin.viz.viewer import Viewer, _indices, _result_points, export_html, skeleton

    shelf = run_scenario("shelf")
    obstacles = [obstacle_from_dict(o) for o in shelf.extra["obstacles"]]
    sight = np.vstack([skeleton(shelf.steps[k], shelf.model)[0]
                       for k in _indices(len(shelf.steps), 8)])
    cam = Viewer(record=True).frame(_result_points(shelf), sight=sight,
                                    obstacles=shelf.extra["obstacles"])
    old = Viewer(record=True).frame(_result_points(shelf))
    assert view.occluded(old["eye"], sight, obstacles) > 0  # the old view is blocked
    assert view.occluded(cam["eye"], sight, obstacles) == 0
    img = screenshot(export_html(shelf, tmp_path / "shelf.html").as_uri(),
                     tmp_path / "shelf.png", budget_ms=2500)
    nodes = np.vstack([s["nodes"] for s in shelf.steps])
    inside, _ = check_robot_pixels(img, expected_box(nodes, cam), minimum=800)
    monkeypatch.setattr(view, "clear_direction", lambda points, obs, c, d, default: default)
    img_old = screenshot(export_html(shelf, tmp_path / "old.html").as_uri(),
                         tmp_path / "old.png", budget_ms=2500)
    shown_old = int(orange_mask(img_old).sum())
    print(f"shelf page: {inside} robot pixels in view, {shown_old} from the old diagonal")
    assert inside > 1.2 * shown_old, (inside, shown_old)


def _grid_pixels(img, robot_box) -> np.ndarray:
    """(u, v) of the grid's grey line pixels, outside the robot's box (its translucent visuals
    are grey too)."""
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    grey = (abs(r - g) < 16) & (abs(g - b) < 16) & (r > 80) & (r < 220)
    u0, v0, u1, v1 = robot_box
    grey[v0:v1, u0:u1] = False
    vs, us = np.nonzero(grey)
    return np.column_stack([us, vs]).astype(float)


@pytest.mark.skipif(CHROMIUM is None, reason=NO_CHROMIUM)
def test_floor_grid_pixels_lie_on_the_floor(tmp_path, ellipse):
    """Issue 27, item 3, on the pixels: the grey line pixels of the exported page lie on the
    grid lines of the floor plane z = 0 as the camera projects them; the transform this project
    once sent (the helper's quarter turn again) draws them elsewhere (a vertical fan)."""
    from scipy.spatial import cKDTree

    from catenary_pin.viz.viewer import GRID_TURN, Viewer, project

    v = Viewer(record=True)
    v.show_result(ellipse)
    segs = _drawn_grid(v.vis.window.tree).reshape(-1, 2, 3)
    assert np.ptp(segs[..., 2]) < 1e-9  # the model: the floor
    t = np.linspace(0.0, 1.0, 800)[:, None]
    uv = project(np.vstack([a + t * (b - a) for a, b in segs]), v.camera, W, H)
    tree = cKDTree(uv[np.isfinite(uv).all(axis=1)])
    box = expected_box(np.vstack([s["nodes"] for s in ellipse.steps]), v.camera)

    def on_lines(viewer, name):
        page = tmp_path / f"{name}.html"
        page.write_text(viewer.static_html(), encoding="utf-8")
        px = _grid_pixels(screenshot(page.as_uri(), tmp_path / f"{name}.png"), box)
        near = tree.query(px, distance_upper_bound=4.0)[0] < 4.0
        return len(px), float(near.mean()) if len(px) else 0.0

    count, share = on_lines(v, "floor")
    bad = Viewer(record=True)
    bad.show_result(ellipse)
    turned = np.eye(4)
    turned[:3, :3] = GRID_TURN
    bad.vis["/Grid"].set_transform(turned @ np.diag([1.0, 1.0, 1.0, 1.0]))
    bad_count, bad_share = on_lines(bad, "fan")
    print(f"grid pixels on the projected floor lines: {share:.0%} of {count}; "
          f"with the old transform {bad_share:.0%} of {bad_count}")
    assert count >= 200 and share >= 0.8, (count, share)
    assert bad_share < 0.5, (bad_count, bad_share)
