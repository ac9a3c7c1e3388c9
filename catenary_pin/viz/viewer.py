"""3-D viewer (meshcat): robots, obstacles, half-spaces, target paths, fields, animations.

The viewer draws a robot at a configuration: its URDF visual geometry when the URDF has some
(through :class:`pinocchio.visualize.MeshcatVisualizer`, translucent), and always a *skeleton*
of capsules between the node points :meth:`catenary_pin.Robot.nodes` in :data:`ROBOT_COLOR`
(pure orange), so that robots without visuals show up and the node chain the catenary method
works on is visible. It also draws obstacles (the dicts of ``to_dict()``), half-spaces (large
thin translucent slabs), the target path (a line), a field (arrows on the nodes), tracking
results as meshcat animations (play and scrub in meshcat's "Animations" panel) and stroboscopic
views (translucent ghost poses), as the paper's figures do.

Example::

    from catenary_pin.track import run_scenario
    from catenary_pin.viz import Viewer, export_html

    result = run_scenario("ellipse", samples=60)
    with Viewer() as v:              # starts a meshcat server (or Viewer(zmq_url=...))
        print(v.url())
        v.show_result(result)        # scene, ghosts and the animation
    export_html(result, "ellipse.html")   # self-contained page, opens without a server

Importing :mod:`catenary_pin` does not import meshcat; this module imports it only inside its
functions, when a viewer is asked for. ``export_html`` needs no server: it records the scene in
memory, the way meshcat's server does, and writes meshcat's page with its JavaScript inlined.
"""

from __future__ import annotations

import base64
import contextlib
import io
import math
import os
import sys
import warnings
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from catenary_pin.viz import server

__all__ = [
    "ENV_ZMQ_URL",
    "FIELD_COLOR",
    "GHOST_COLOR",
    "ROBOT_COLOR",
    "Viewer",
    "export_html",
    "play",
    "scene_html",
]

ENV_ZMQ_URL = "CATENARY_MESHCAT_URL"
"""Environment variable: ZMQ URL of a running meshcat server to connect to (else one starts)."""

ROBOT_COLOR = 0xFF8000
"""Colour of the node skeleton (pure orange: easy to find on a screenshot)."""
GHOST_COLOR = 0xA8A8B0
PATH_COLOR = 0xE00000
FIELD_COLOR = 0x00A050
OBSTACLE_COLOR = 0x707070
HALFSPACE_COLOR = 0xD02060
PLATFORM_COLOR = 0x2060D0

_Y = np.array([0.0, 1.0, 0.0])


# --- small geometry helpers ----------------------------------------------------------------
def _rotation_y_to(d: np.ndarray) -> np.ndarray:
    """A rotation taking the y axis (meshcat's cylinder axis) to the unit vector ``d``."""
    d = np.asarray(d, dtype=float)
    n = np.linalg.norm(d)
    if n < 1e-12:
        return np.eye(3)
    d = d / n
    c = float(_Y @ d)
    if c < -1.0 + 1e-12:
        return np.diag([1.0, -1.0, -1.0])  # half turn about x
    v = np.cross(_Y, d)
    vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + vx + vx @ vx / (1.0 + c)


def _rotation_z_to(d: np.ndarray) -> np.ndarray:
    """A rotation taking the z axis to the unit vector ``d``."""
    # y -> d composed after z -> y (a quarter turn about x)
    rx = np.array([[1.0, 0, 0], [0, 0, 1.0], [0, -1.0, 0]])  # maps z to y
    return _rotation_y_to(d) @ rx


def _matrix(R: np.ndarray | None = None, t=None, scale=None) -> np.ndarray:
    M = np.eye(4)
    if R is not None:
        M[:3, :3] = R
    if scale is not None:
        M[:3, :3] = M[:3, :3] @ np.diag(scale)
    if t is not None:
        M[:3, 3] = t
    return M


#: meshcat draws its floor grid as a three.js ``GridHelper`` (lines in its local x-z plane, normal
#: +y) turned a quarter turn about x, so that it lies in the world's x-y plane; the turn is the
#: helper's own, at ``/Grid/<object>`` (meshcat's ``set_object`` appends ``<object>``), and
#: ``set_transform("/Grid")`` places the group above it. A transform sent to ``/Grid`` must
#: therefore not carry the turn again: that drew the grid as a vertical fan of lines.
GRID_TURN = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


def grid_matrix(origin, spacing: float) -> np.ndarray:
    """The ``/Grid`` transform that puts meshcat's grid flat (normal +z) at ``origin``, with
    cells of ``spacing`` times the helper's own (0.5): a translation and a scale, since the
    helper below it keeps its own quarter turn (:data:`GRID_TURN`)."""
    return _matrix(np.eye(3), origin, scale=[spacing] * 3)


def robot_root(model) -> np.ndarray | None:
    """Where a robot stands: the world placement of its root link (Pinocchio's universe frame,
    which the URDF's root link is fixed to), None without a Pinocchio model."""
    if model is None or not hasattr(model, "model"):
        return None
    import pinocchio as pin

    data = model.model.createData()
    pin.forwardKinematics(model.model, data, pin.neutral(model.model))
    return np.array(data.oMi[0].translation, dtype=float)


def _segment(a, b) -> tuple[np.ndarray, np.ndarray, float]:
    """(midpoint, rotation, length) placing a unit cylinder (along y) from ``a`` to ``b``."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    d = b - a
    length = float(np.linalg.norm(d))
    return (a + b) / 2.0, _rotation_y_to(d), length


def _chain_edges(n: int) -> list[tuple[int, int]]:
    return [(i, i + 1) for i in range(n - 1)]


def _indices(n: int, k: int) -> list[int]:
    """``k`` (at least 2) indices spread over ``range(n)``, first and last included."""
    if n <= 0:
        return []
    return sorted({int(round(x)) for x in np.linspace(0, n - 1, min(n, max(2, k)))})


def _finite_points(points) -> np.ndarray:
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    return p[np.all(np.isfinite(p), axis=1)]


def _as_dict(obj) -> dict:
    return obj if isinstance(obj, dict) else obj.to_dict()


# --- skeletons of tracking results ----------------------------------------------------------------
def skeleton(step: dict, model=None) -> tuple[np.ndarray, list[tuple[int, int]]]:
    """(points, edges) drawn for one step: the node chain, or the Delta's arms and platform."""
    if "elbows" in step and "base_joints" in step and "attachments" in step:
        b = np.asarray(step["base_joints"], dtype=float).reshape(-1, 3)
        e = np.asarray(step["elbows"], dtype=float).reshape(-1, 3)
        a = np.asarray(step["attachments"], dtype=float).reshape(-1, 3)
        k = len(b)
        pts = np.vstack([b, e, a])
        edges = [(i, k + i) for i in range(k)] + [(k + i, 2 * k + i) for i in range(k)]
        edges += [(2 * k + i, 2 * k + (i + 1) % k) for i in range(k)]  # platform triangle
        edges += [(i, (i + 1) % k) for i in range(k)]  # base triangle
        return pts, edges
    if model is not None and step.get("q") is not None:
        pts = np.asarray(model.nodes(np.asarray(step["q"], dtype=float)))
    else:
        pts = np.asarray(step["nodes"], dtype=float).reshape(-1, 3)
    return pts, _chain_edges(len(pts))


def default_field(result) -> np.ndarray:
    """The common field the run's solver used by default (unit vector, world frame)."""
    model = getattr(result, "model", None)
    if model is not None and model.kind == "planar" and model.structure.plane is not None:
        theta = (result.options or {}).get("theta")
        theta = np.pi / 2 if theta is None else float(theta)
        p = model.structure.plane
        return np.cos(theta) * np.asarray(p.ex) + np.sin(theta) * np.asarray(p.ey)
    return np.array([0.0, 0.0, -1.0])


def _result_points(result) -> np.ndarray:
    pts = []
    model = getattr(result, "model", None)
    if model is not None and hasattr(model, "model"):
        # The robot's root (its base link stands on it, and the floor grid with it) is in the
        # picture, not only the nodes (an S-R-S arm's first node is its shoulder, above it).
        import pinocchio as pin

        data = model.model.createData()
        pin.forwardKinematics(model.model, data, pin.neutral(model.model))
        pts.append(np.array([data.oMi[0].translation, data.oMi[1].translation]))
    for s in result.steps:
        pts.append(skeleton(s, None)[0])
        if s.get("target_position") is not None:
            pts.append(np.asarray(s["target_position"], dtype=float).reshape(1, 3))
    for o in (result.extra or {}).get("obstacles", []) or []:
        o = _as_dict(o)
        if o.get("type") == "mesh":
            pts.append(np.asarray(o["vertices"], dtype=float))
        elif "center" in o:
            c = np.asarray(o["center"], dtype=float)
            r = np.linalg.norm(o["half_extents"]) if "half_extents" in o else (
                float(o.get("radius", 0.0)) + float(o.get("half_length", 0.0)))
            pts.append(np.vstack([c - r, c + r]))
    return _finite_points(np.vstack(pts)) if pts else np.zeros((0, 3))


# --- offline recording (no server) ---------------------------------------------------------------
class _RecordingWindow:
    """Stands in for meshcat's ``ViewerWindow``: keeps the scene tree as meshcat's server does.

    :meth:`get_scene` returns meshcat's standalone page (its JavaScript inlined) that replays the
    recorded commands synchronously, in order, animations last.
    """

    web_url = None
    zmq_url = None
    server_proc = None

    def __init__(self):
        from meshcat.servers.tree import SceneTree

        self.tree = SceneTree()

    def send(self, command) -> None:
        import umsgpack
        from meshcat.servers.tree import SceneTree, find_node

        data = command.lower()
        packed = umsgpack.packb(data)
        cmd = data["type"]
        path = [p for p in data["path"].split("/") if p]
        node = find_node(self.tree, path)
        if cmd == "set_object":
            node.object = packed
            node.properties = []
        elif cmd == "set_transform":
            node.transform = packed
        elif cmd == "set_property":
            node.properties.append(packed)
        elif cmd == "set_animation":
            node.animation = packed
        elif cmd == "delete":
            if path:
                parent = find_node(self.tree, path[:-1])
                parent.pop(path[-1], None)
            else:
                self.tree = SceneTree()

    def get_scene(self) -> str:
        from meshcat.servers.tree import walk

        blobs, animations = [], []
        for node in walk(self.tree):
            if node.object is not None:
                blobs.append(node.object)
            blobs.extend(node.properties)
            if node.transform is not None:
                blobs.append(node.transform)
            if node.animation is not None:
                animations.append(node.animation)
        return scene_html(blobs + animations)


def _viewer_js() -> str:
    import meshcat

    js = Path(meshcat.__file__).resolve().parent / "viewer" / "dist" / "main.min.js"
    return js.read_text(encoding="utf-8")


def scene_html(commands: Sequence[bytes], title: str = "catenary_pin") -> str:
    """A standalone meshcat page replaying msgpack ``commands`` (meshcat's JS inlined)."""
    payload = ",\n".join(f'"{base64.b64encode(c).decode("ascii")}"' for c in commands)
    js = _viewer_js().replace("</script", "<\\/script")
    return f"""<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><title>{title}</title>
<style>body {{ margin: 0; }} #meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
</style></head>
<body>
<div id="meshcat-pane"></div>
<script>
{js}
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
var commands = [
{payload}
];
for (var i = 0; i < commands.length; i++) {{
  var s = atob(commands[i]);
  var bytes = new Uint8Array(s.length);
  for (var j = 0; j < s.length; j++) {{ bytes[j] = s.charCodeAt(j); }}
  viewer.handle_command_bytearray(bytes);
}}
</script>
</body>
</html>
"""


# --- the viewer ----------------------------------------------------------------
class _ResultViews:
    """Drawing a tracking result: the scene, ghosts and an animation (mixed into
    :class:`Viewer`, which provides the primitives)."""

    def show_result(self, result, ghosts: int = 8, field=True, animate: bool = True,
                    fps: float = 30.0, loop: bool = True, name: str = "robot") -> None:
        """The scene of a :class:`~catenary_pin.track.TrackResult`: camera, obstacles,
        half-spaces, target path, ghosts (``ghosts`` poses, 0 for none), the robot at the first
        step with the field's arrows (``field``: True for the solver's default field, a vector,
        or False) and, with ``animate``, the animation of the run."""
        if not result.steps:
            raise ValueError("the result has no steps to show")
        pts = _result_points(result)
        planar = result.model is not None and result.model.kind == "planar"
        extra = result.extra or {}
        # the robot's node points at the drawn poses: the camera keeps them in view (viz.view)
        sight = np.vstack([skeleton(result.steps[k], result.model)[0]
                           for k in _indices(len(result.steps), max(ghosts, 1))])
        self.frame(pts, direction=(0.0, -0.35, 1.0) if planar else (1.0, 0.75, 0.55),
                   floor=robot_root(result.model), sight=sight,
                   obstacles=extra.get("obstacles") or ())
        if extra.get("obstacles"):
            self.show_obstacles(extra["obstacles"])
        if extra.get("halfspaces"):
            self.show_halfspaces(extra["halfspaces"])
        targets = [s["target_position"] for s in result.steps
                   if s.get("target_position") is not None]
        if targets:
            self.show_path(targets)
        if ghosts:
            self.ghosts(result, count=ghosts)
        fvec = None
        if field is True:
            fvec = default_field(result)
        elif field is not False and field is not None:
            fvec = np.asarray(field, dtype=float)
        self._show_step(result, 0, name, fvec)
        if animate:
            self.animate(result, fps=fps, loop=loop, name=name, field=fvec)

    def _show_step(self, result, i: int, name: str, field=None) -> None:
        s = result.steps[i]
        if result.model is not None:
            self.show(result.model, np.asarray(s["q"], dtype=float), name=name, field=field)
        else:
            pts, edges = skeleton(s)
            self.draw_skeleton(f"{name}/skeleton", pts, edges)
            if s.get("platform_position") is not None:
                self._show_platform(name, s)
            if field is not None:
                self.show_field(np.asarray(s["attachments"]), field, name=f"{name}/field")

    def _show_platform(self, name: str, s: dict) -> None:
        g = self._meshcat.geometry
        path = f"{name}/platform"
        self._set_once(path, g.Sphere(self.size * 0.06), self._material(PLATFORM_COLOR))
        self[path].set_transform(_matrix(t=s["platform_position"]))

    def ghosts(self, result, every: int | None = None, count: int = 8, name: str = "ghosts",
               color: int = GHOST_COLOR, opacity: float = 0.35) -> list[int]:
        """Stroboscopic view: translucent copies of the poses of every ``every``-th step (or
        ``count`` poses spread over the run, first and last included). Returns the steps drawn.
        """
        n = len(result.steps)
        idx = list(range(0, n, every)) if every else _indices(n, count)
        if idx and every and idx[-1] != n - 1:
            idx.append(n - 1)
        for k in idx:
            pts, edges = skeleton(result.steps[k], result.model)
            self.draw_skeleton(f"{name}/{k}", pts, edges, color=color, opacity=opacity,
                               radius=self.size * 0.02)
        return idx

    def animate(self, result, fps: float = 30.0, loop: bool = True, name: str = "robot",
                field=None, play: bool = True):
        """Send the run as a meshcat animation, one frame per step (meshcat's "Animations"
        panel plays, pauses and scrubs it). Returns the ``meshcat.animation.Animation``."""
        from meshcat.animation import Animation

        if not result.steps:
            raise ValueError("the result has no steps to animate")
        if self.camera is None:
            self.frame(_result_points(result), floor=robot_root(result.model))
        self._show_step(result, 0, name, field)  # creates the animated objects
        r = self.size * 0.035
        anim = Animation(default_framerate=fps)
        root = self.vis["catenary"]
        for i, s in enumerate(result.steps):
            frame = anim.at_frame(root, i)
            pts, edges = skeleton(s, result.model)
            placements = self._skeleton_placements(f"{name}/skeleton", pts, edges, r)
            if result.model is not None:
                q = np.asarray(s["q"], dtype=float)
                placements.update(self._urdf_placements(name, q))
            elif s.get("platform_position") is not None:
                placements[f"{name}/platform"] = _matrix(t=s["platform_position"])
            if field is not None:
                fnodes = pts if result.model is not None else np.asarray(s["attachments"])
                for j, p in enumerate(fnodes):
                    placements[f"{name}/field/{j}"] = _matrix(t=p)
            for path, M in placements.items():
                f = frame[path]
                scale = np.linalg.norm(M[:3, :3], axis=0)
                R = M[:3, :3] / np.where(scale > 0, scale, 1.0)
                f.set_transform(_matrix(R, M[:3, 3]))
                f.set_property("scale", "vector3", [float(x) for x in scale])
        reps = 1_000_000 if loop else 1
        self.vis.set_animation(anim, play=play, repetitions=reps)
        return anim


class Viewer(_ResultViews):
    """A meshcat visualizer with catenary_pin's drawing functions.

    Args:
        zmq_url: ZMQ URL of a running meshcat server (``meshcat-server`` prints it). None: the
            environment variable :data:`ENV_ZMQ_URL` if set, else a server is started (a
            subprocess listening on ``host`` only, stopped by :meth:`close` or at exit). A
            server that does not answer within ``timeout`` seconds raises
            :class:`~catenary_pin.viz.server.ViewerConnectionError`.
        host: interface of a started server: 127.0.0.1 (default, this machine only); another
            address opens the viewer to the network, with a warning.
        record: draw into memory only (no server; :meth:`static_html` still works). Used by
            :func:`export_html`.
        open: open the viewer page in a web browser.
        quiet: hide meshcat's "You can open the visualizer..." message.
    """

    def __init__(self, zmq_url: str | None = None, *, record: bool = False, open: bool = False,
                 quiet: bool = True, host: str = server.LOOPBACK, timeout: float = 5.0):
        import meshcat

        self._meshcat = meshcat
        self._server = None
        if record:
            self.vis = meshcat.Visualizer(window=_RecordingWindow())
        else:
            if zmq_url is None:
                zmq_url = os.environ.get(ENV_ZMQ_URL) or None
            if zmq_url is None:
                self._server, zmq_url, _ = server.start(host)
            try:
                server.probe(zmq_url, timeout)
            except server.ViewerConnectionError:
                self.close()
                raise
            out = io.StringIO() if quiet else sys.stdout
            with contextlib.redirect_stdout(out):
                self.vis = meshcat.Visualizer(zmq_url=zmq_url)
            if open:
                self.vis.open()
        self.recording = record
        self.size = 1.0  # length scale of the scene (radii, arrows); set by frame()
        self.camera: dict | None = None
        self._created: set[str] = set()
        self._pin_viz: dict[str, Any] = {}
        self._center = np.zeros(3)

    # --- life cycle ---------------------------------------------------------------------------
    def url(self) -> str | None:
        """URL of the viewer page (None for a recording viewer)."""
        return self.vis.url()

    @property
    def zmq_url(self) -> str | None:
        return self.vis.window.zmq_url

    @property
    def started_server(self) -> bool:
        return self._server is not None

    def wait(self) -> None:
        """Block until a browser is connected."""
        self.vis.wait()

    def close(self) -> None:
        """Stop the server this viewer started (a server it connected to keeps running)."""
        proc = self._server
        if proc is not None and proc.poll() is None:
            proc.kill()
            proc.wait()
        vis = getattr(self, "vis", None)
        sock = getattr(getattr(vis, "window", None), "zmq_socket", None)
        if sock is not None:
            sock.close(linger=0)

    def __enter__(self) -> Viewer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def clear(self) -> None:
        """Delete everything drawn (meshcat's grid, axes and lights stay)."""
        self.vis["catenary"].delete()
        self._created.clear()
        self._pin_viz.clear()

    def static_html(self) -> str:
        """A standalone HTML page of the current scene and animation (meshcat's JS inlined)."""
        return self.vis.static_html()

    def __getitem__(self, path: str):
        return self.vis["catenary"][path]

    # --- camera -------------------------------------------------------------------------------
    def frame(self, points, direction=(1.0, 0.75, 0.55), margin: float = 1.15,
              floor=None, sight=None, obstacles=()) -> dict:
        """Point the camera at ``points`` (their bounding ball) from ``direction``; lay the floor
        grid flat at ``floor`` (a point: the robot's root), else under the lowest point. With
        ``obstacles`` (dicts of ``to_dict()`` or shapes) and ``sight`` (the robot's points), the
        direction is the one nearest ``direction`` from which the obstacles hide the fewest of
        them (:func:`catenary_pin.viz.view.clear_direction`).

        Also sets :attr:`size` (the scene's length scale: radii and arrows follow it). Returns
        ``{"eye", "target", "up", "fov"}`` (world frame; ``fov`` vertical, degrees), kept in
        :attr:`camera` (for :func:`project`).
        """
        p = _finite_points(points)
        if len(p) == 0:
            p = np.zeros((1, 3))
        lo, hi = p.min(axis=0), p.max(axis=0)
        center = (lo + hi) / 2.0
        radius = max(float(np.max(np.linalg.norm(p - center, axis=1))), 1e-3)
        fov = 75.0  # meshcat's default camera
        dist = margin * radius / math.sin(math.radians(fov) / 2.0)
        d = np.asarray(direction, dtype=float)
        d = d / np.linalg.norm(d)
        if sight is not None and len(obstacles):
            from catenary_pin.obstacles.shapes import obstacle_from_dict
            from catenary_pin.viz.view import clear_direction

            shapes = [obstacle_from_dict(o) if isinstance(o, dict) else o for o in obstacles]
            d = clear_direction(_finite_points(sight), shapes, center, dist, d)
        offset = dist * d
        # meshcat's orbit controls look at the world origin: the scene (under "catenary") is
        # moved so that its centre is there, and the camera placed around it.
        self.vis["catenary"].set_transform(_matrix(t=-center))
        self.vis["/Cameras/default"].set_transform(np.eye(4))
        self.vis["/Axes"].set_transform(_matrix(t=-center))  # the world axes stay at the origin
        cam = self.vis["/Cameras/default/rotated/<object>"]
        # The camera sits in the frame "rotated" (a quarter turn about x: three.js is y-up).
        cam.set_property("position", [float(offset[0]), float(offset[2]), float(-offset[1])])
        cam.set_property("near", float(dist / 1000.0))
        cam.set_property("far", float(dist * 20.0))
        grid = max(1.0, 10 ** math.floor(math.log10(max(radius, 1e-9))))
        at = (np.array([center[0], center[1], lo[2]]) if floor is None
              else np.asarray(floor, dtype=float))
        self.vis["/Grid"].set_transform(grid_matrix(at - center, grid))  # the scene's shift too
        self.size = radius
        self._center = center
        self.camera = {"eye": center + offset, "target": center, "up": np.array([0, 0, 1.0]),
                       "fov": fov}
        return self.camera

    # --- primitives ---------------------------------------------------------------------------
    def _material(self, color: int, opacity: float = 1.0, basic: bool = False):
        g = self._meshcat.geometry
        cls = g.MeshBasicMaterial if basic else g.MeshLambertMaterial
        kw = {"transparent": True, "opacity": float(opacity)} if opacity < 1.0 else {}
        return cls(color=color, **kw)

    def _set_once(self, path: str, geometry, material) -> None:
        if path not in self._created:
            self[path].set_object(geometry, material)
            self._created.add(path)

    def _skeleton_placements(self, path: str, points, edges, radius: float):
        """{node path: 4x4 matrix} of the spheres and unit cylinders of a skeleton."""
        out = {}
        for i, p in enumerate(np.asarray(points, dtype=float)):
            out[f"{path}/node{i}"] = _matrix(t=p)
        for k, (i, j) in enumerate(edges):
            mid, R, length = _segment(points[i], points[j])
            out[f"{path}/link{k}"] = _matrix(R, mid, [1.0, max(length, 1e-9), 1.0])
        return out

    def draw_skeleton(self, path: str, points, edges=None, color: int = ROBOT_COLOR,
                      opacity: float = 1.0, radius: float | None = None) -> None:
        """Capsules (cylinders and spheres) along ``edges`` between ``points`` (default: chain)."""
        g = self._meshcat.geometry
        points = np.asarray(points, dtype=float).reshape(-1, 3)
        edges = _chain_edges(len(points)) if edges is None else list(edges)
        r = self.size * 0.035 if radius is None else float(radius)
        mat = self._material(color, opacity)
        for i in range(len(points)):
            self._set_once(f"{path}/node{i}", g.Sphere(r * 1.35), mat)
        for k in range(len(edges)):
            self._set_once(f"{path}/link{k}", g.Cylinder(1.0, r), mat)
        for p, M in self._skeleton_placements(path, points, edges, r).items():
            self[p].set_transform(M)

    def show(self, robot, q, name: str = "robot", urdf_visuals: bool = True,
             urdf_opacity: float = 0.35, color: int = ROBOT_COLOR, radius: float | None = None,
             field=None) -> np.ndarray:
        """Draw ``robot`` (a :class:`catenary_pin.Robot`) at configuration ``q``.

        The node skeleton is always drawn (``color``); the URDF's visual geometry too when it has
        some (``urdf_visuals``), translucent (``urdf_opacity``) so that the skeleton inside shows.
        With ``field`` (a 3-vector or one per node) the field's arrows are drawn on the nodes.
        The first call frames the camera on the robot. Returns the node points.
        """
        q = robot.check_q(q)
        nodes = np.asarray(robot.nodes(q))
        if self.camera is None:
            reach = float(getattr(robot, "reach", 0.0) or 0.0)
            base = nodes[0]
            pts = np.vstack([nodes, base + reach * np.eye(3) * 0.8, base - reach * np.eye(3) * 0.8])
            self.frame(pts, floor=robot_root(robot))
        if urdf_visuals:
            pv = self._urdf_visualizer(robot, name, urdf_opacity)
            if pv is not None:
                pv.display(q)
        self.draw_skeleton(f"{name}/skeleton", nodes, color=color, radius=radius)
        if field is not None:
            self.show_field(nodes, field, name=f"{name}/field")
        return nodes

    def _urdf_visualizer(self, robot, name: str, opacity: float):
        """Pinocchio's MeshcatVisualizer of the robot's URDF visuals (None if it has none)."""
        if name in self._pin_viz:
            return self._pin_viz[name]
        pv = None
        urdf = getattr(robot, "urdf", None)
        if urdf is not None and Path(urdf).is_file():
            import pinocchio as pin
            from pinocchio.visualize import MeshcatVisualizer

            from catenary_pin.robots.model import example_robot_data_dir

            # package://NAME/... resolves under a folder holding NAME: the URDF's folder and
            # its parents, example-robot-data's robots, its own folder and share/ (its meshes
            # are package://example-robot-data/robots/...)
            here = Path(urdf).resolve().parent
            dirs = [str(here), *(str(p) for p in list(here.parents)[:3])]
            erd = example_robot_data_dir()
            if erd is not None:
                dirs += [str(erd), str(erd.parent), str(erd.parent.parent)]
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    gm = pin.buildGeomFromUrdf(robot.model, str(urdf), pin.GeometryType.VISUAL,
                                               package_dirs=dirs)
            except Exception as e:  # noqa: BLE001 - a viewer must not fail on odd URDF meshes
                warnings.warn(f"viewer: URDF visuals of {robot.name!r} not loaded ({e}); "
                              "drawing the node skeleton only", stacklevel=3)
                gm = None
            if gm is not None and gm.ngeoms > 0:
                for go in gm.geometryObjects:
                    c = np.array(go.meshColor, dtype=float)
                    c[3] = min(float(c[3]), opacity)
                    go.meshColor = c
                pv = MeshcatVisualizer(robot.model, None, gm)
                pv.initViewer(viewer=self.vis["catenary"])
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    pv.loadViewerModel(rootNodeName=f"{name}/urdf")
        self._pin_viz[name] = pv
        return pv

    def _urdf_placements(self, name: str, q) -> dict[str, np.ndarray]:
        """{path relative to catenary/: 4x4} of the URDF visuals at ``q`` (as pinocchio's)."""
        pv = self._pin_viz.get(name)
        if pv is None:
            return {}
        import pinocchio as pin

        pin.forwardKinematics(pv.model, pv.data, q)
        pin.updateGeometryPlacements(pv.model, pv.data, pv.visual_model, pv.visual_data)
        out = {}
        for gid, go in enumerate(pv.visual_model.geometryObjects):
            M = pv.visual_data.oMg[gid].homogeneous @ np.diag(
                np.concatenate([np.asarray(go.meshScale, dtype=float), [1.0]]))
            out[pv.getViewerNodeName(go, pin.GeometryType.VISUAL)] = M
        return out

    def show_obstacles(self, obstacles: Iterable, name: str = "obstacles",
                       color: int = OBSTACLE_COLOR, opacity: float = 0.85) -> None:
        """Draw obstacles: dicts of ``to_dict()`` (box, sphere, capsule, mesh) or the objects."""
        g = self._meshcat.geometry
        mat = self._material(color, opacity)
        for k, ob in enumerate(obstacles):
            o = _as_dict(ob)
            kind, path = o.get("type"), f"{name}/{k}"
            R = np.asarray(o.get("rotation", np.eye(3)), dtype=float)
            if kind == "box":
                self._set_once(path, g.Box((2.0 * np.asarray(o["half_extents"])).tolist()), mat)
                self[path].set_transform(_matrix(R, o["center"]))
            elif kind == "sphere":
                self._set_once(path, g.Sphere(float(o["radius"])), mat)
                self[path].set_transform(_matrix(t=o["center"]))
            elif kind == "capsule":
                c, r, h = np.asarray(o["center"], float), float(o["radius"]), float(
                    o["half_length"])
                axis = R[:, 2]
                self._set_once(f"{path}/body", g.Cylinder(2.0 * h, r), mat)
                self[f"{path}/body"].set_transform(_matrix(_rotation_y_to(axis), c))
                for s, end in (("a", c - h * axis), ("b", c + h * axis)):
                    self._set_once(f"{path}/{s}", g.Sphere(r), mat)
                    self[f"{path}/{s}"].set_transform(_matrix(t=end))
            elif kind == "mesh":
                from scipy.spatial import ConvexHull

                v = np.asarray(o["vertices"], dtype=float)
                hull = ConvexHull(v)
                faces = np.array(hull.simplices, dtype=np.uint32)
                # orient the faces outwards (meshcat shades front faces)
                centroid = v.mean(axis=0)
                for f in faces:
                    n = np.cross(v[f[1]] - v[f[0]], v[f[2]] - v[f[0]])
                    if n @ (v[f[0]] - centroid) < 0:
                        f[1], f[2] = f[2], f[1]
                self._set_once(path, g.TriangularMeshGeometry(v, faces), mat)
            else:
                warnings.warn(f"viewer: obstacle {k} of unknown type {kind!r} not drawn",
                              stacklevel=2)

    def show_halfspaces(self, halfspaces: Iterable, name: str = "halfspaces",
                        extent: float | None = None, color: int = HALFSPACE_COLOR,
                        opacity: float = 0.25) -> None:
        """Draw the planes ``n.x = offset`` of half-spaces ``n.x <= offset`` as thin slabs.

        ``halfspaces``: dicts ``{"normal", "offset"}`` or objects with those attributes. Each
        slab is ``2 * extent`` wide (default: 1.5 times the scene size), centred on the point
        of the plane nearest the scene centre, and drawn on the forbidden side.
        """
        g = self._meshcat.geometry
        mat = self._material(color, opacity)
        e = 1.5 * self.size if extent is None else float(extent)
        thick = 0.02 * e
        for k, h in enumerate(halfspaces):
            if isinstance(h, dict):
                n, off = np.asarray(h["normal"], float), float(h["offset"])
            else:
                n, off = np.asarray(h.normal, float), float(h.offset)
            n = np.concatenate([n, np.zeros(3 - len(n))]) if len(n) < 3 else n
            norm = np.linalg.norm(n)
            if norm < 1e-12:
                continue
            n, off = n / norm, off / norm
            p0 = self._center - (n @ self._center - off) * n + 0.5 * thick * n
            path = f"{name}/{k}"
            self._set_once(path, g.Box([2 * e, 2 * e, thick]), mat)
            self[path].set_transform(_matrix(_rotation_z_to(n), p0))

    def show_path(self, points, name: str = "path", color: int = PATH_COLOR,
                  radius: float | None = None) -> None:
        """Draw the polyline through ``points`` (a line and a thin tube, WebGL lines are 1 px)."""
        g = self._meshcat.geometry
        p = _finite_points(points)
        if len(p) < 2:
            return
        self[f"{name}/line"].set_object(g.Line(g.PointsGeometry(p.T.astype(np.float32)),
                                                g.LineBasicMaterial(color=color)))
        self._created.add(f"{name}/line")
        r = self.size * 0.006 if radius is None else float(radius)
        self.draw_skeleton(f"{name}/tube", p, color=color, radius=r)

    def show_field(self, nodes, field, name: str = "field", length: float | None = None,
                   color: int = FIELD_COLOR) -> None:
        """Arrows (cylinder and cone) of the field on each node.

        ``field``: one vector (a common field, e.g. gravity ``[0, 0, -1]``) or one per node.
        Arrows are ``length`` long (default 0.12 of the scene size), scaled by the vectors'
        norms relative to the largest.
        """
        g = self._meshcat.geometry
        nodes = np.asarray(nodes, dtype=float).reshape(-1, 3)
        f = np.asarray(field, dtype=float)
        f = np.broadcast_to(f, nodes.shape) if f.ndim == 1 else f.reshape(nodes.shape)
        norms = np.linalg.norm(f, axis=1)
        top = float(norms.max()) if len(norms) else 0.0
        L = 0.12 * self.size if length is None else float(length)
        mat = self._material(color)
        for i, (p, v, nv) in enumerate(zip(nodes, f, norms, strict=True)):
            path = f"{name}/{i}"
            if top <= 0 or nv <= 1e-12 * top:
                self[path].set_property("visible", False)
                continue
            ell = L * nv / top
            shaft, head = 0.7 * ell, 0.3 * ell
            self._set_once(f"{path}/shaft", g.Cylinder(shaft, 0.04 * L), mat)
            self._set_once(f"{path}/head", g.Cylinder(head, radiusTop=0.0,
                                                      radiusBottom=0.1 * L), mat)
            R = _rotation_y_to(v)
            d = v / nv
            self[path].set_transform(_matrix(t=p))
            self[path].set_property("visible", True)
            self[f"{path}/shaft"].set_transform(_matrix(R, d * shaft / 2))
            self[f"{path}/head"].set_transform(_matrix(R, d * (shaft + head / 2)))

    # --- results ------------------------------------------------------------------------------


def project(points, camera: dict, width: int, height: int) -> np.ndarray:
    """Pixel coordinates ``(u, v)`` (v downwards) of world ``points`` seen by ``camera``
    (:attr:`Viewer.camera`) in a ``width`` x ``height`` canvas; NaN behind the camera."""
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    eye, target, up = (np.asarray(camera[k], dtype=float) for k in ("eye", "target", "up"))
    f = target - eye
    f /= np.linalg.norm(f)
    r = np.cross(f, up)
    r /= np.linalg.norm(r)
    u = np.cross(r, f)
    d = p - eye
    x, y, z = d @ r, d @ u, d @ f
    t = math.tan(math.radians(camera["fov"]) / 2.0)
    aspect = width / height
    with np.errstate(divide="ignore", invalid="ignore"):
        ndc_x = x / (z * t * aspect)
        ndc_y = y / (z * t)
    out = np.stack([(ndc_x + 1) / 2 * width, (1 - ndc_y) / 2 * height], axis=1)
    out[z <= 0] = np.nan
    return out


def export_html(result, path: str | os.PathLike, viewer: Viewer | None = None,
                ghosts: int = 8, fps: float = 30.0, loop: bool = True) -> Path:
    """Write a self-contained HTML page of ``result``'s scene and animation to ``path``.

    The page inlines meshcat's JavaScript and the scene (no network access, no server needed;
    open it as a file). Without ``viewer`` the scene is recorded in memory (no server starts);
    with one, the scene is drawn there too and the page is the server's ``static_html``.
    Written atomically. Returns the path.
    """
    from catenary_pin.track.output import atomic_write

    own = viewer is None
    v = Viewer(record=True) if own else viewer
    try:
        v.show_result(result, ghosts=ghosts, fps=fps, loop=loop)
        html = v.static_html()
    finally:
        if own:
            v.close()
    return atomic_write(path, lambda f: f.write(html))


def play(result, zmq_url: str | None = None, ghosts: int = 8, fps: float = 30.0) -> Viewer:
    """A :class:`Viewer` (connected to ``zmq_url``, else :data:`ENV_ZMQ_URL`, else a new
    server) showing and playing ``result``. Close it to stop a server it started."""
    v = Viewer(zmq_url)
    v.show_result(result, ghosts=ghosts, fps=fps)
    return v
