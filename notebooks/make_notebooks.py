"""Generate the example notebooks of catenary_pin (the source of truth for ``notebooks/*.ipynb``).

Each notebook is a list of cells written here as plain strings, so that reviews read Python and
Markdown instead of JSON. The files are written without outputs and with fixed cell ids, so
regenerating them is byte-for-byte reproducible.

Usage::

    python notebooks/make_notebooks.py          # (re)write the notebooks next to this script
    python notebooks/make_notebooks.py --check  # exit 1 if a notebook on disk is out of date
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import nbformat
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

HERE = Path(__file__).resolve().parent

# A figure helper shared by every notebook: the library's plotting functions select the Agg
# backend, so figures are rendered to PNG explicitly and displayed as images (works the same in
# Jupyter, nbclient and on a headless machine).
SHOW = '''\
import io

import matplotlib.pyplot as plt
import numpy as np
from IPython.display import Image, Markdown, display


def show(fig, dpi=90):
    """Display a matplotlib figure as a PNG image and close it."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    display(Image(buf.getvalue()))


def table(rows, header=("quantity", "value")):
    """A small Markdown table from (name, value) pairs."""
    def fmt(v):
        return f"{v:.4g}" if isinstance(v, float) else str(v)
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(fmt(v) for v in row) + " |" for row in rows]
    display(Markdown("\\n".join(lines)))
'''

# --- 01: planar robot among obstacles (Section 4.1) ----------------------------------------------
NB01 = [
    ("md", """\
# 01 - A planar 7-link arm among obstacles (Section 4.1, Figures 18 and 19)

The bundled `planar7` robot has seven links of length 10, its base at the origin, and starts with
the end effector at $(10, 45)$. The common field is $(\\cos\\theta, \\sin\\theta)$ with
$\\theta = 5\\pi/8$, which gives the chain a concavity towards the fourth quadrant. Two grey boxes
are obstacles, three half-planes (red lines) bound the admissible region.

An operator script of moves from {stand by, N, E, S, W, NE, SE, SW, NW} (step 0.75) drives the
end effector. Each step is **one convex solve** with the local linear constraints (47)-(48) built
from the current configuration: a link near an obstacle must not cross the line parallel to it
through the closest obstacle point. `catenary_pin.track.planar.run` plays the default script."""),
    ("code", SHOW),
    ("code", """\
import time
from collections import Counter

from catenary_pin.track.planar import DEFAULT_MOVES, run, planar_figure

t0 = time.perf_counter()
result = run()  # the default scene and operator script
elapsed = time.perf_counter() - t0
print(f"{len(result.steps)} steps in {elapsed:.1f} s")
print("moves:", dict(Counter(DEFAULT_MOVES)))"""),
    ("md", "## Summary of the run"),
    ("code", """\
s = result.summary
keys = ["steps", "succeeded", "failed", "partial", "blocked", "min_obstacle_distance",
        "min_interpolated_distance", "max_halfspace_violation", "steps_with_active_planes",
        "max_position_error", "solve_time_median_s", "problems_built"]
table([(k, s[k]) for k in keys])"""),
    ("md", """\
Every step is safe: the independent coal check (link capsules of radius 0.5 against the boxes,
also along the joint-space motion between two steps) keeps a positive distance, and every node
stays inside the half-planes (negative violation). The solver compiles only a couple of problem
shapes and re-solves them with new parameter values."""),
    ("code", """\
assert s["failed"] == 0 and s["succeeded"] == s["steps"] == len(DEFAULT_MOVES)
assert s["min_obstacle_distance"] > 0 and s["min_interpolated_distance"] > 0
assert s["max_halfspace_violation"] <= 0"""),
    ("md", """\
## Stroboscopic view with the local constraints of a busy step

`planar_figure` draws the start pose (black), every 6th pose (grey), the final pose (blue), the
end-effector path (green), and, for one step, its plane constraints (magenta) on the
configuration they were built from (cyan), as in Figure 19. We pick the last step with the most
plane constraints."""),
    ("code", """\
planes = [sum(c["kind"] == "plane" for c in st["active_constraints"]) for st in result.steps]
busy = len(planes) - 1 - int(np.argmax(planes[::-1]))
print(f"step {busy} ({result.steps[busy]['move']}) has {planes[busy]} plane constraints")
for c in result.steps[busy]["active_constraints"]:
    print(f"  link {c['link']} vs obstacle {c['obstacle']}: distance {c['distance']:.3f}, "
          f"normal {np.round(c['normal'], 3).tolist()}")
show(planar_figure(result, constraints_step=busy))"""),
    ("md", """\
## Proposition 5: steps that cannot be made in full

When the full step would be unsafe (or the convex program is infeasible), the target
$x' + \\delta(x_E - x')$ is tried for $\\delta = 1, 1/2, 1/4, \\dots$ and the first safe solution
is kept (status `partial`, `reached_fraction` $= \\delta$). Proposition 5 guarantees a feasible
problem for $\\delta$ small enough; $\\delta = 0$ means the arm stood still (the move was blocked).
The next step starts from where the arm *is*."""),
    ("code", """\
partial = [st for st in result.steps if st["status"] == "partial"]
table([(st["index"], st["move"], st["reached_fraction"], st["min_distance"]) for st in partial],
      header=("step", "move", "reached fraction", "min distance"))
assert len(partial) == s["partial"] > 0
assert all(st["success"] and st["reached_fraction"] < 1 for st in partial)

frac = np.array([st["reached_fraction"] for st in result.steps])
dist = np.array([st["min_distance"] for st in result.steps])
fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
a1.step(range(len(frac)), frac, where="mid")
a1.set_ylabel("reached fraction")
a1.set_title("Proposition 5: fraction of each commanded step carried out")
a2.semilogy(range(len(dist)), dist, ".-")
a2.set_ylabel("min link-obstacle distance")
a2.set_xlabel("step")
a2.grid(True, which="both", lw=0.3)
show(fig)"""),
    ("md", """\
The blocked steps are the NW/W moves that push the arm against the lower box: the arm stops
about 0.002 from it and waits until the operator's commands lead away."""),
]

# --- 02: arm on a cart (Section 4.2.1, Figure 20) ------------------------------------------------
NB02 = [
    ("md", """\
# 02 - The arm on a cart: horizontal field modes and concavity (Section 4.2.1, Figure 20)

The `cart9` robot is a planar 7-link arm on a cart that moves along $x$; the whole arm turns
about a vertical axis. The field acts in the (rotating) vertical plane of the arm: its vertical
component sets the **concavity** (`up`: the chain sags below the chord base-target; `down`: it
arches above), its horizontal component (`forward`, `none`, `backward`) leans the arm. The cart
weight $\\gamma_K$ keeps the cart near the centre of its track.

`run_scenario('cart', ...)` moves the end effector from $(30, 0, 10)$ to $(20, 20, 30)$ in 50
steps, one convex solve per step. By default the nodes stay above the track plane (the paper's
(18), $z_i \\ge 0$); a sagging chain would then lie on that floor, slack, so the `up` runs here
are made with `floor=False` to show the shape the field gives."""),
    ("code", SHOW),
    ("code", """\
import time

from catenary_pin.track.scenarios import run_scenario

MODES = ("forward", "none", "backward")
CONCAVITIES = ("up", "down")
runs = {}
t0 = time.perf_counter()
for h in MODES:
    for c in CONCAVITIES:
        runs[h, c] = run_scenario("cart", horizontal=h, concavity=c, floor=(c == "down"))
print(f"6 runs of {len(runs['none', 'up'].steps)} steps in {time.perf_counter() - t0:.1f} s")"""),
    ("md", """\
## Shape numbers of the final poses

From each result's `.summary`: `signed_area` (area between the node polyline and the chord
base-target in the arm plane, positive when the chain sags), `mean_offset` (mean signed distance
of the nodes from the chord, positive above), the final `cart_position`, and `max_plane_offset`
(how far any node leaves the vertical plane through the turn axis: zero up to rounding)."""),
    ("code", """\
rows = []
for (h, c), r in runs.items():
    sm = r.summary
    rows.append((h, c, f"{sm['succeeded']}/{sm['steps']}", sm["signed_area"], sm["mean_offset"],
                 sm["cart_position"], sm["max_plane_offset"]))
table(rows, header=("horizontal", "concavity", "succeeded", "signed_area", "mean_offset",
                    "cart_position", "max_plane_offset"))"""),
    ("code", """\
for (h, c), r in runs.items():
    sm = r.summary
    assert sm["failed"] == 0, (h, c)
    assert sm["max_plane_offset_relative"] < 1e-9  # the arm stays in its vertical plane
    # concavity up: the chain sags below the chord; down: it arches above it
    assert (sm["signed_area"] > 0) == (c == "up") and (sm["mean_offset"] < 0) == (c == "up")
# the horizontal mode moves the cart: forward > none > backward, for both concavities
for c in CONCAVITIES:
    pos = [runs[h, c].summary["cart_position"] for h in MODES]
    assert pos[0] > pos[1] > pos[2], pos"""),
    ("md", """\
## Figure 20: final poses in the vertical arm plane

Coordinates in the plane of the arm: $u$ is the horizontal distance from the turn axis (towards
the end effector), $v$ the height. Both concavities are overlaid in each panel; the dashed line
is the chord from the turn-axis node to the target."""),
    ("code", """\
def plane_coords(nodes):
    nodes = np.asarray(nodes)
    d = nodes - nodes[0]
    horiz = d[-1, :2] / np.linalg.norm(d[-1, :2])
    return np.c_[d[:, :2] @ horiz, nodes[:, 2]]

fig, axes = plt.subplots(1, 3, figsize=(13, 5), sharey=True)
for ax, h in zip(axes, MODES):
    for c, colour in zip(CONCAVITIES, ("tab:blue", "tab:orange")):
        r = runs[h, c]
        uv = plane_coords(r.steps[-1]["nodes"])
        ax.plot(uv[:, 0], uv[:, 1], "o-", color=colour, lw=2,
                label=f"concavity {c} (cart at x = {r.summary['cart_position']:.1f})")
    ax.plot([uv[0, 0], uv[-1, 0]], [uv[0, 1], uv[-1, 1]], "k--", lw=0.8)
    ax.plot(uv[-1, 0], uv[-1, 1], "r*", ms=14, label="target (20, 20, 30)")
    ax.set_title(f"{h} horizontal field")
    ax.set_xlabel("u (horizontal, arm plane)")
    ax.set_aspect("equal")
    ax.grid(True, lw=0.3)
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.14))
axes[0].set_ylabel("v (height)")
fig.suptitle("Figure 20: effect of the horizontal field on the final pose")
show(fig)"""),
    ("md", """\
## The whole motion in 3-D (Figure 21 (d))

`plot_result` draws the stroboscopic view of one run: the cart track (thick grey), the first
(black) and last (blue) poses and the straight target path (red, dashed)."""),
    ("code", """\
from catenary_pin.track.plot import plot_result

show(plot_result(runs["none", "up"], poses=10,
                 title="cart9, no horizontal field, concavity up: 51 exact solves"))"""),
]

# --- 03: PA-10 ellipse (Section 4.2.2, Figures 22 and 23) ---------------------------------------
NB03 = [
    ("md", """\
# 03 - PA-10 follows an ellipse with constant attitude (Section 4.2.2, Figures 22 and 23)

The PA-10 is a spherical-revolute-spherical (S-R-S) arm. With the end-effector attitude fixed
(Z-Y-Z Euler angles $[0, \\pi/2, 0]$: the tool axis points along world $+x$) the wrist centre is
fixed too, and the only free node of the convex program is the elbow. The end effector runs once
around an ellipse in the vertical plane in front of the shoulder (240 samples, the last one back
at the first target); each sample is one solve, warm-started by the previous configuration only
to pick the branch."""),
    ("code", SHOW),
    ("code", """\
import time

import pinocchio as pin

from catenary_pin.track.plot import plot_result
from catenary_pin.track.scenarios import run_scenario

t0 = time.perf_counter()
result = run_scenario("ellipse", robot="pa10")
print(f"{len(result.steps)} steps in {time.perf_counter() - t0:.1f} s")
sm = result.summary
table([(k, sm[k]) for k in ("steps", "succeeded", "failed", "max_position_error",
                            "max_orientation_error", "max_joint_step", "closure_joint",
                            "closure_position", "solve_time_median_s")])"""),
    ("md", """\
## Stroboscopic view (Figure 22)

Grey: intermediate poses; black/blue: first and last pose (the same: the loop closes); orange
arrows: the tool axis, constant along the path."""),
    ("code", "show(plot_result(result, poses=16))"),
    ("md", """\
## Joint trajectories: continuity and closure

The solver has no cost on joint motion, yet the joint values vary smoothly: the largest change
between two samples is about 0.02 rad, and after one turn the configuration is the starting one
(the method is global: the same target gives the same configuration)."""),
    ("code", """\
Q = np.array([st["q"] for st in result.steps])
dq = np.abs(np.diff(Q, axis=0)).max(axis=1)
fig, (a1, a2) = plt.subplots(2, 1, figsize=(9, 6), sharex=True,
                             gridspec_kw={"height_ratios": [3, 1]})
for j in range(Q.shape[1]):
    a1.plot(Q[:, j], label=f"joint {j + 1}")
a1.set_ylabel("joint value (rad)")
a1.set_title("PA-10 joint trajectories along the ellipse")
a1.legend(ncol=4, fontsize=8)
a1.grid(True, lw=0.3)
a2.plot(range(1, len(Q)), dq, ".", ms=3)
a2.set_ylabel("max |dq| (rad)")
a2.set_xlabel("sample")
a2.grid(True, lw=0.3)
show(fig)
closure = np.abs(Q[-1] - Q[0]).max()
print(f"max joint step {dq.max():.4f} rad; closure |q_N - q_0|_inf = {closure:.2e}")
assert sm["failed"] == 0
assert dq.max() < 0.05
assert np.abs(Q[-1] - Q[0]).max() < 1e-6 and sm["closure_joint"] < 1e-6"""),
    ("md", """\
## Forward-kinematics errors

Recomputed here with Pinocchio, independently of the solver's own check: position and attitude
errors of every sample."""),
    ("code", """\
robot = result.model
pos_err, rot_err = [], []
for st in result.steps:
    M = robot.ee_pose(np.asarray(st["q"]))
    R = np.asarray(st["target_rotation"])
    pos_err.append(np.linalg.norm(M.translation - np.asarray(st["target_position"])))
    rot_err.append(np.linalg.norm(pin.log3(M.rotation.T @ R)))
pos_err, rot_err = np.array(pos_err), np.array(rot_err)
fig, ax = plt.subplots(figsize=(9, 3.5))
ax.semilogy(np.maximum(pos_err, 1e-17), ".", ms=3, label="position error (m)")
ax.semilogy(np.maximum(rot_err, 1e-17), ".", ms=3, label="attitude error (rad)")
ax.set_xlabel("sample")
ax.set_title("FK errors (zeros drawn at 1e-17)")
ax.legend()
ax.grid(True, which="both", lw=0.3)
show(fig)
print(f"max position error {pos_err.max():.2e} m, max attitude error {rot_err.max():.2e} rad")
assert pos_err.max() < 1e-7 and rot_err.max() < 1e-7"""),
]

# --- 04: Delta forward kinematics (Section 2.5) --------------------------------------------------
NB04 = [
    ("md", """\
# 04 - Forward kinematics of the Delta robot by convex programming (Section 2.5)

Give the moving platform a fictitious weight, relax every lower arm into "at most its length"
and let the platform fall: if the mechanism assembles and the three lower arms can hold the
weight in tension, the lowest point of the convex feasible set is the assembled configuration.
No initial guess is needed. `catenary_pin.delta` compares the convex answer with the classical
three-sphere intersection (`analytic_forward`)."""),
    ("code", SHOW),
    ("code", """\
import time

import catenary_pin.delta as delta
from catenary_pin.delta import (DEFAULT_DELTA, DeltaForwardProblem, analytic_forward,
                                arm_tensions, delta_forward, sweep)

print(DEFAULT_DELTA)
r = delta_forward([0.2, 0.4, 0.1])
print(r.status, "platform", np.round(r.platform_position, 6),
      "analytic", np.round(analytic_forward(DEFAULT_DELTA, [0.2, 0.4, 0.1]), 6))
print("lower-arm tensions (duals of the arm cones):", np.round(r.arm_tension, 4))"""),
    ("md", """\
## Convex vs analytic over a sweep

`sweep(n=6)` gives $6^3 = 216$ actuator triples in $[0, 0.6]^3$ rad (all with positive arm
tensions for the default geometry). One `DeltaForwardProblem` is compiled once and re-solved."""),
    ("code", """\
angles = sweep(DEFAULT_DELTA, n=6)
problem = DeltaForwardProblem(DEFAULT_DELTA)
t0 = time.perf_counter()
results = [problem.solve(a) for a in angles]
elapsed = time.perf_counter() - t0
err = np.array([res.analytic_error for res in results])
tension = np.array([res.arm_tension.min() for res in results])
print(f"{len(angles)} solves in {elapsed:.2f} s; all success: {all(x.success for x in results)}")
print(f"max |convex - analytic| = {err.max():.2e} m")

fig, (a1, a2) = plt.subplots(1, 2, figsize=(12, 4))
a1.semilogy(err, ".")
a1.set_xlabel("triple (lexicographic)")
a1.set_ylabel("platform error vs analytic (m)")
a1.set_title("convex forward kinematics: error over the sweep")
a1.grid(True, which="both", lw=0.3)
a2.semilogx(tension, np.maximum(err, 1e-12), ".")
a2.set_xlabel("smallest lower-arm tension (unit weight)")
a2.set_ylabel("error (m)")
a2.set_title("error grows where an arm is nearly slack")
a2.grid(True, which="both", lw=0.3)
show(fig)
assert all(x.success for x in results) and err.max() < 1e-6"""),
    ("md", """\
## Why the platform must be locked

The paper's program (23)-(29) keeps the platform horizontal ($z_1 = z_2 = z_3$) and its edges at
most $d_{ij}$ long. As the module docstring explains, that is not rigid: the triangle may shrink,
and the **yaw about the vertical axis stays free** (9 coordinates - 3 edges - 2 height equalities
= 4 degrees of freedom, one more than the real Delta). At the assembly, the KKT conditions then
need the horizontal arm forces to have zero moment about the vertical axis, a fourth equation on
three tensions, which fails for non-symmetric angles: the optimum yaws a little and is not a
configuration of the robot. `catenary_pin` replaces (25)-(29) by the linear equalities
$P_i - P_1 = a_i - a_1$ (translation only); `lock_platform=False` reproduces the paper's
version."""),
    ("code", """\
doc = delta.__doc__
print(doc[doc.index("Constraints (28)-(29)"):doc.index("catenary_pin therefore")])"""),
    ("code", """\
paper = DeltaForwardProblem(DEFAULT_DELTA, lock_platform=False)

def yaw_deg(res):
    off = res.attachments - res.platform_position
    return np.degrees(np.arctan2(off[0, 1], off[0, 0]))

rows = []
for a in ([0.3, 0.3, 0.3], [0.0, 0.3, 0.6], [0.6, 0.0, 0.3]):
    p, q = paper.solve(a), problem.solve(a)
    rows.append((str(a), p.status, yaw_deg(p), p.analytic_error, q.status, q.analytic_error))
table(rows, header=("angles", "paper (23)-(29)", "paper yaw (deg)", "paper error (m)",
                    "locked", "locked error (m)"))
paper_ok = np.array([paper.solve(a).success for a in angles])
print(f"paper formulation: {paper_ok.sum()}/{len(angles)} of the sweep admissible; "
      f"locked: {len(angles)}/{len(angles)}")
assert paper.solve([0.3, 0.3, 0.3]).success  # symmetric: no moment about the vertical
assert not paper.solve([0.0, 0.3, 0.6]).success and problem.solve([0.0, 0.3, 0.6]).success
assert paper_ok.sum() < len(angles)"""),
    ("md", """\
The yaw of the paper's optimum is small (about 0.1 degree for the default proportions, a few
$10^{-5}$ m of platform error) but real: the optimum is not a pose of the mechanism.

## The arm-tension condition

For the locked program the KKT conditions at the assembly $C$ read
$\\sum_i \\lambda_i (C - c_i)/L_2 = -e_z$, $\\lambda_i \\ge 0$: the three lower arms hold a unit
weight **in tension** (`arm_tensions`). Where a tension would have to be negative (an arm would
have to push), the convex optimum is lower than the assembly with that arm slack, and the solver
reports `inadmissible`. The map below fixes $\\theta_3 = 0$ and varies $\\theta_1, \\theta_2$ over
$[-0.3, 1.0]$ rad: colours are the smallest static tension, the black line is tension zero, dots
are convex successes and crosses convex failures."""),
    ("code", """\
vals = np.linspace(-0.3, 1.0, 14)
T = np.full((len(vals), len(vals)), np.nan)
ok = np.zeros_like(T, dtype=bool)
for i, t1 in enumerate(vals):
    for j, t2 in enumerate(vals):
        a = [t1, t2, 0.0]
        T[j, i] = arm_tensions(DEFAULT_DELTA, a).min()
        ok[j, i] = problem.solve(a).success
fig, ax = plt.subplots(figsize=(6.5, 5.5))
m = ax.pcolormesh(vals, vals, T, cmap="coolwarm_r", vmin=-0.6, vmax=0.6, shading="nearest")
ax.contour(vals, vals, T, levels=[0.0], colors="k")
g1, g2 = np.meshgrid(vals, vals)
ax.plot(g1[ok], g2[ok], "k.", ms=4, label="convex: success")
ax.plot(g1[~ok], g2[~ok], "kx", ms=4, label="convex: inadmissible")
fig.colorbar(m, label="smallest lower-arm tension")
ax.set_xlabel("theta 1 (rad)")
ax.set_ylabel("theta 2 (rad)")
ax.set_title("theta 3 = 0: convex success exactly where the arms pull")
ax.set_aspect("equal")
ax.legend(loc="upper right", fontsize=8)
show(fig)
margin = np.abs(T) > 1e-3  # away from the boundary itself
assert np.array_equal(ok[margin], (T > 0)[margin])
assert (~ok).any() and ok.any()"""),
    ("md", """\
## The mechanism

`run_scenario('delta', n=3)` runs a small sweep in a snake order; `plot_result` draws the base
triangle, the upper and lower arms and the platform for a few of the triples."""),
    ("code", """\
from catenary_pin.track.plot import plot_result
from catenary_pin.track.scenarios import run_scenario

show(plot_result(run_scenario("delta", n=3)))"""),
]

# --- 05: gravity shapes the arm (Section 2.3, Figures 8-10) --------------------------------------
NB05 = [
    ("md", """\
# 05 - The field direction shapes the arm (Section 2.3, Figures 8-10)

A redundant arm reaches a target with infinitely many configurations; in the catenary method the
parameter that picks one is the **field** (the paper's gravity vector). For the planar chain the
common field is $c = (\\cos\\theta, \\sin\\theta)$ and the nodes are pulled along $-c$: like a
rope hanging between the base and the target, the chain bulges in the direction $-c$.

We use the bundled `planar7` robot (7 links of length 10, base at the origin)."""),
    ("code", SHOW),
    ("code", """\
import catenary_pin
from catenary_pin.collision import ConvexMesh, Sphere, min_distance

robot = catenary_pin.load_robot("planar7")
LINK_RADIUS = 0.5


def solve(theta, target, **kw):
    res = catenary_pin.IKSolver(robot, theta=theta, **kw).solve([*target, 0.0])
    return res


def cross2(d, pts):
    # z component of d x p for 2-D points: which side of the line through 0 along d
    return d[0] * pts[:, 1] - d[1] * pts[:, 0]


def draw(ax, nodes, **kw):
    ax.plot(nodes[:, 0], nodes[:, 1], "o-", ms=3, **kw)


def pull_arrow(ax, theta, at, length=8, **kw):
    d = -length * np.array([np.cos(theta), np.sin(theta)])  # nodes are pulled along -c
    ax.annotate("", xy=(at[0] + d[0], at[1] + d[1]), xytext=at,
                arrowprops={"arrowstyle": "->", "lw": 2, **kw})


def finish(ax, title):
    ax.plot(0, 0, "ks", ms=8)
    ax.set_aspect("equal")
    ax.grid(True, lw=0.3)
    ax.set_title(title)"""),
    ("md", """\
## One target, eight field directions

The target $(30, 30)$ is reached every time; the arm's shape follows the field. Arrows show the
pull $-c$ for each $\\theta$ in the same colour."""),
    ("code", """\
target = (30.0, 30.0)
thetas = np.arange(8) * np.pi / 4
fig, ax = plt.subplots(figsize=(7.5, 7.5))
colours = plt.cm.hsv(np.arange(8) / 8)
for th, col in zip(thetas, colours):
    res = solve(th, target)
    assert res.success and np.linalg.norm(res.nodes[-1, :2] - target) < 1e-5
    draw(ax, res.nodes, color=col, label=f"theta = {th / np.pi:.2f} pi")
    pull_arrow(ax, th, (-35, 45), color=col)
ax.plot(*target, "r*", ms=16)
ax.text(-35, 53, "pull -c", ha="center")
ax.legend(loc="lower right", fontsize=8)
ax.set_xlim(-45, 50)
ax.set_ylim(-20, 58)
finish(ax, "planar7 reaching (30, 30): the field direction picks the configuration")
show(fig)"""),
    ("md", """\
## (a) An obstacle inside the workspace (Figure 8)

A disc of radius 9 centred at $(20, 20)$ lies on the segment from the base to the target
$(40, 40)$. Choosing the field **orthogonal to the segment base-obstacle centre**
($\\theta = 3\\pi/4$ or $7\\pi/4$) makes the chain bulge to one side of that segment, clear of
the obstacle. We check every link capsule (radius 0.5) against the obstacle with coal
(`min_distance`), and sweep $\\theta$ to see that the orthogonal fields are the best choices and
that fields along the segment collide."""),
    ("code", """\
centre, radius, target_a = np.array([20.0, 20.0]), 9.0, (40.0, 40.0)
disc = [Sphere([*centre, 0.0], radius)]
d_seg = centre / np.linalg.norm(centre)  # direction base -> obstacle centre


def clearance(theta, target, obstacles):
    res = solve(theta, target)
    assert res.success
    return min_distance(res.nodes, LINK_RADIUS, obstacles)[0], res.nodes


sweep_th = np.linspace(0, 2 * np.pi, 33)[:-1]
clear = np.array([clearance(th, target_a, disc)[0] for th in sweep_th])
orth = [3 * np.pi / 4, 7 * np.pi / 4]  # c orthogonal to d_seg
fig, (a1, a2) = plt.subplots(1, 2, figsize=(13, 6), gridspec_kw={"width_ratios": [1.1, 1]})
a1.add_patch(plt.Circle(centre, radius, color="0.6"))
a1.plot([0, 60 * d_seg[0]], [0, 60 * d_seg[1]], "k:", lw=1)
for th, col in zip(orth + [np.pi / 4], ("tab:blue", "tab:green", "tab:red")):
    dist, nodes = clearance(th, target_a, disc)
    draw(a1, nodes, color=col, lw=2, label=f"theta = {th / np.pi:.2f} pi: distance {dist:.2f}")
    # every free node strictly on one side of the line base - obstacle centre
    side = np.sign(cross2(d_seg, nodes[1:-1, :2]))
    if th in orth:
        assert dist > 0 and len(set(side)) == 1, (th, dist, side)
a1.plot(*target_a, "r*", ms=14)
a1.legend(loc="upper left", fontsize=8)
finish(a1, "(a) field orthogonal to base-obstacle: the arm keeps to one side")
a2.plot(sweep_th / np.pi, clear, ".-")
a2.axhline(0, color="k", lw=0.8)
for th in orth:
    a2.axvline(th / np.pi, color="tab:blue", ls="--", lw=1)
a2.set_xlabel("theta / pi")
a2.set_ylabel("min link-obstacle distance (negative: collision)")
a2.set_title("clearance vs field direction (dashed: orthogonal fields)")
a2.grid(True, lw=0.3)
show(fig)
best = sweep_th[np.argmax(clear)]
assert min(abs(best - th) for th in orth) < 1e-9  # the orthogonal fields give the most clearance
assert clearance(np.pi / 4, target_a, disc)[0] < 0  # a field along the segment collides"""),
    ("md", """\
## (b) A conic region to avoid (Figure 9)

A wedge with its vertex $V = (15, 15)$ pointing at the base (half-angle 30 degrees around the
direction base-vertex) must be avoided while reaching $(10, 50)$. The field is chosen
**orthogonal to the segment base-vertex**, with the pull towards the side of the target
($\\theta = 7\\pi/4$, pull towards the upper left): the chain bends away from the wedge. The
opposite orthogonal field pulls the chain into it: the guideline fixes the direction, the target
fixes its sense."""),
    ("code", """\
V, half, length = np.array([15.0, 15.0]), np.deg2rad(30), 60.0
axis = V / np.linalg.norm(V)


def rotate(v, a):
    return np.array([np.cos(a) * v[0] - np.sin(a) * v[1], np.sin(a) * v[0] + np.cos(a) * v[1]])


corners = np.array([V, V + length * rotate(axis, half), V + length * rotate(axis, -half)])
wedge = [ConvexMesh(np.array([[*p, z] for p in corners for z in (-20.0, 20.0)]))]
target_b = (10.0, 50.0)
good, bad = 7 * np.pi / 4, 3 * np.pi / 4
fig, ax = plt.subplots(figsize=(7, 7))
ax.add_patch(plt.Polygon(corners, color="0.6", label="region to avoid"))
ax.plot([0, V[0]], [0, V[1]], "k:", lw=1)
results_b = {}
for th, col in ((good, "tab:blue"), (bad, "tab:red")):
    dist, nodes = clearance(th, target_b, wedge)
    results_b[th] = (dist, nodes)
    draw(ax, nodes, color=col, lw=2, label=f"theta = {th / np.pi:.2f} pi: distance {dist:.2f}")
    pull_arrow(ax, th, (-20, 20), color=col)
ax.plot(*target_b, "r*", ms=14)
ax.set_xlim(-30, 50)
ax.set_ylim(-30, 60)
ax.legend(loc="lower right", fontsize=8)
finish(ax, "(b) field orthogonal to base-vertex, pulling towards the target's side")
show(fig)
assert abs(np.cos(good) * axis[0] + np.sin(good) * axis[1]) < 1e-12  # orthogonal to base-V
assert results_b[good][0] > 0  # the guideline field avoids the wedge
assert results_b[bad][0] < 0  # the opposite sense does not
assert np.all(cross2(axis, results_b[good][1][1:, :2]) > 0)  # all on the target's side"""),
    ("md", """\
## (c) A vertical stripe workspace (Figure 10)

The admissible workspace is the stripe $-4 \\le x \\le 8$; the target is $(3, 50)$. The walls are
passed to the solver as half-spaces $n \\cdot x \\le o$:
`halfspaces=[((1, 0, 0), xmax), ((-1, 0, 0), -xmin)]`. With a **vertical** field the chain folds
along the stripe and never presses against the walls: the constraints are not even needed. With a
horizontal field the chain would bulge out of the stripe; with the walls imposed it is pressed
against them and cannot stretch all its links (status `inadmissible`)."""),
    ("code", """\
xmin, xmax, target_c = -4.0, 8.0, (3.0, 50.0)
walls = [((1, 0, 0), xmax), ((-1, 0, 0), -xmin)]
cases = [(np.pi / 2, True), (-np.pi / 2, True), (np.pi / 2, False), (0.0, False), (0.0, True)]
fig, axes = plt.subplots(1, len(cases), figsize=(15, 5), sharey=True)
outcome = {}
for ax, (th, with_walls) in zip(axes, cases):
    res = solve(th, target_c, halfspaces=walls if with_walls else ())
    inside = bool(np.all((res.nodes[:, 0] >= xmin - 1e-9) & (res.nodes[:, 0] <= xmax + 1e-9)))
    outcome[th, with_walls] = (res.success, inside, res.status)
    ax.axvspan(xmin, xmax, color="tab:green", alpha=0.15)
    ax.axvline(xmin, color="r" if with_walls else "0.5", lw=1.5)
    ax.axvline(xmax, color="r" if with_walls else "0.5", lw=1.5)
    draw(ax, res.nodes, color="tab:blue" if res.success else "tab:red", lw=2)
    pull_arrow(ax, th, (-15, 35), color="k")
    ax.plot(*target_c, "r*", ms=14)
    ax.set_xlim(-28, 28)
    finish(ax, f"theta = {th / np.pi:.2f} pi, walls {'on' if with_walls else 'off'}\\n"
               f"{res.status}, inside: {inside}")
fig.suptitle("(c) vertical stripe: the vertical field keeps the arm inside")
show(fig)
table([(f"{th / np.pi:.2f} pi", w, *o) for (th, w), o in outcome.items()],
      header=("theta", "walls", "success", "inside stripe", "status"))
for th in (np.pi / 2, -np.pi / 2):
    assert outcome[th, True][:2] == (True, True)  # vertical field, walls imposed: succeeds
assert outcome[np.pi / 2, False][:2] == (True, True)  # ... and even without the walls
assert outcome[0.0, False][0] and not outcome[0.0, False][1]  # horizontal: leaves the stripe
assert not outcome[0.0, True][0]  # horizontal with walls: no admissible solution"""),
]

NOTEBOOKS: dict[str, list[tuple[str, str]]] = {
    "01_planar_obstacles.ipynb": NB01,
    "02_cart_gravity_modes.ipynb": NB02,
    "03_pa10_ellipse.ipynb": NB03,
    "04_delta_forward_kinematics.ipynb": NB04,
    "05_gravity_shapes_the_arm.ipynb": NB05,
}


def build(name: str, cells: list[tuple[str, str]]) -> nbformat.NotebookNode:
    """The notebook of ``cells``, without outputs, with stable cell ids."""
    stem = name.split("_", 1)[0]
    nb = new_notebook()
    nb.metadata = {
        "kernelspec": {"display_name": "Python 3", "language": "python", "name": "python3"},
        "language_info": {"name": "python"},
    }
    for k, (kind, src) in enumerate(cells):
        cell = new_markdown_cell(src) if kind == "md" else new_code_cell(src)
        cell.id = f"nb{stem}-{k:02d}"
        nb.cells.append(cell)
    nbformat.validate(nb)
    return nb


def render(name: str) -> str:
    return nbformat.writes(build(name, NOTEBOOKS[name])) + "\n"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--check", action="store_true",
                   help="do not write; exit 1 if a notebook on disk differs from its source")
    p.add_argument("--dir", type=Path, default=HERE, help="output folder (default: this one)")
    args = p.parse_args(argv)
    stale = []
    for name in NOTEBOOKS:
        path = args.dir / name
        text = render(name)
        if args.check:
            if not path.exists() or path.read_text(encoding="utf-8") != text:
                stale.append(name)
        else:
            path.write_text(text, encoding="utf-8")
            print(f"wrote {path}")
    if args.check:
        if stale:
            print("out of date (run python notebooks/make_notebooks.py): " + ", ".join(stale))
            return 1
        print(f"{len(NOTEBOOKS)} notebooks up to date")
    return 0


if __name__ == "__main__":
    sys.exit(main())
