# ---
# jupyter:
#   jupytext:
#     formats: ipynb,py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#       format_version: '1.3'
#       jupytext_version: 1.19.8
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # 05 - The field direction shapes the arm (Section 2.3, Figures 8-10)
#
# A redundant arm reaches a target with infinitely many configurations; in the catenary method the
# parameter that picks one is the **field** (the paper's gravity vector). For the planar chain the
# common field is $c = (\cos\theta, \sin\theta)$ and the nodes are pulled along $-c$: like a
# rope hanging between the base and the target, the chain bulges in the direction $-c$.
#
# We use the bundled `planar7` robot (7 links of length 10, base at the origin). The claims made
# below are checked by `tests/test_notebook_claims.py`.

# %%
import io

import matplotlib.pyplot as plt
import numpy as np
from IPython.display import Image, Markdown, display

import catenary_pin
from catenary_pin.obstacles import ConvexMesh, Sphere, min_distance


def show(fig, dpi=90):
    """Display a matplotlib figure as a PNG image and close it."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    display(Image(buf.getvalue()))


def table(rows, header=("quantity", "value")):
    """Display a small Markdown table of rows (by default (name, value) pairs)."""

    def fmt(v):
        return f"{v:.4g}" if isinstance(v, float) else str(v)

    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(fmt(v) for v in row) + " |" for row in rows]
    display(Markdown("\n".join(lines)))


# %%
robot = catenary_pin.load_robot("planar7")
LINK_RADIUS = 0.5


def solve(theta, target, **kw):
    return catenary_pin.IKSolver(robot, theta=theta, **kw).solve([*target, 0.0])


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
    ax.set_title(title)


# %% [markdown]
# ## One target, eight field directions
#
# The target $(30, 30)$ is reached every time; the arm's shape follows the field. Arrows show the
# pull $-c$ for each $\theta$ in the same colour.

# %%
target = (30.0, 30.0)
thetas = np.arange(8) * np.pi / 4
fig, ax = plt.subplots(figsize=(7.5, 7.5))
colours = plt.cm.hsv(np.arange(8) / 8)
reached = []
for th, col in zip(thetas, colours, strict=True):
    res = solve(th, target)
    reached.append((f"{th / np.pi:.2f} pi", res.status,
                    float(np.linalg.norm(res.nodes[-1, :2] - target))))
    draw(ax, res.nodes, color=col, label=f"theta = {th / np.pi:.2f} pi")
    pull_arrow(ax, th, (-35, 45), color=col)
ax.plot(*target, "r*", ms=16)
ax.text(-35, 53, "pull -c", ha="center")
ax.legend(loc="lower right", fontsize=8)
ax.set_xlim(-45, 50)
ax.set_ylim(-20, 58)
finish(ax, "planar7 reaching (30, 30): the field direction picks the configuration")
show(fig)
table(reached, header=("theta", "status", "tip distance to target"))

# %% [markdown]
# ## (a) An obstacle inside the workspace (Figure 8)
#
# A disc of radius 9 centred at $(20, 20)$ lies on the segment from the base to the target
# $(40, 40)$. Choosing the field **orthogonal to the segment base-obstacle centre**
# ($\theta = 3\pi/4$ or $7\pi/4$) makes the chain bulge to one side of that segment, clear of
# the obstacle. We check every link capsule (radius 0.5) against the obstacle with coal
# (`min_distance`), and sweep $\theta$ to see that the orthogonal fields are the best choices and
# that fields along the segment collide.

# %%
centre, radius, target_a = np.array([20.0, 20.0]), 9.0, (40.0, 40.0)
disc = [Sphere([*centre, 0.0], radius)]
d_seg = centre / np.linalg.norm(centre)  # direction base -> obstacle centre


def clearance(theta, target, obstacles):
    res = solve(theta, target)
    return min_distance(res.nodes, LINK_RADIUS, obstacles)[0], res.nodes


sweep_th = np.linspace(0, 2 * np.pi, 33)[:-1]
clear = np.array([clearance(th, target_a, disc)[0] for th in sweep_th])
orth = [3 * np.pi / 4, 7 * np.pi / 4]  # c orthogonal to d_seg
fig, (a1, a2) = plt.subplots(1, 2, figsize=(13, 6), gridspec_kw={"width_ratios": [1.1, 1]})
a1.add_patch(plt.Circle(centre, radius, color="0.6"))
a1.plot([0, 60 * d_seg[0]], [0, 60 * d_seg[1]], "k:", lw=1)
rows = []
for th, col in zip([*orth, np.pi / 4], ("tab:blue", "tab:green", "tab:red"), strict=True):
    dist, nodes = clearance(th, target_a, disc)
    draw(a1, nodes, color=col, lw=2, label=f"theta = {th / np.pi:.2f} pi: distance {dist:.2f}")
    # are all free nodes strictly on one side of the line base - obstacle centre?
    one_side = len(set(np.sign(cross2(d_seg, nodes[1:-1, :2])))) == 1
    rows.append((f"{th / np.pi:.2f} pi", dist, one_side))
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
table(rows, header=("theta", "min distance", "free nodes on one side"))
print(f"most clearance over the sweep at theta = {sweep_th[np.argmax(clear)] / np.pi:.2f} pi")

# %% [markdown]
# ## (b) A conic region to avoid (Figure 9)
#
# A wedge with its vertex $V = (15, 15)$ pointing at the base (half-angle 30 degrees around the
# direction base-vertex) must be avoided while reaching $(10, 50)$. The field is chosen
# **orthogonal to the segment base-vertex**, with the pull towards the side of the target
# ($\theta = 7\pi/4$, pull towards the upper left): the chain bends away from the wedge. The
# opposite orthogonal field pulls the chain into it: the guideline fixes the direction, the target
# fixes its sense.

# %%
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
rows = []
for th, col in ((good, "tab:blue"), (bad, "tab:red")):
    dist, nodes = clearance(th, target_b, wedge)
    draw(ax, nodes, color=col, lw=2, label=f"theta = {th / np.pi:.2f} pi: distance {dist:.2f}")
    pull_arrow(ax, th, (-20, 20), color=col)
    rows.append((f"{th / np.pi:.2f} pi", dist, bool(np.all(cross2(axis, nodes[1:, :2]) > 0))))
ax.plot(*target_b, "r*", ms=14)
ax.set_xlim(-30, 50)
ax.set_ylim(-30, 60)
ax.legend(loc="lower right", fontsize=8)
finish(ax, "(b) field orthogonal to base-vertex, pulling towards the target's side")
show(fig)
table(rows, header=("theta", "min distance", "all nodes on the target's side"))

# %% [markdown]
# ## (c) A vertical stripe workspace (Figure 10)
#
# The admissible workspace is the stripe $-4 \le x \le 8$; the target is $(3, 50)$. The walls are
# passed to the solver as half-spaces $n \cdot x \le o$:
# `halfspaces=[((1, 0, 0), xmax), ((-1, 0, 0), -xmin)]`. With a **vertical** field the chain folds
# along the stripe and never presses against the walls: the constraints are not even needed. With a
# horizontal field the chain would bulge out of the stripe; with the walls imposed it is pressed
# against them, and the paper's auxiliary forces cannot stretch all its links. The solver's last
# admissibility stage then holds an intermediate node (chosen from the slack pattern) and solves
# the two shorter chains: the arm lies along the wall, every link stretched
# (`res.extras["admissibility"]` names the stage).

# %%
xmin, xmax, target_c = -4.0, 8.0, (3.0, 50.0)
walls = [((1, 0, 0), xmax), ((-1, 0, 0), -xmin)]
cases = [(np.pi / 2, True), (-np.pi / 2, True), (np.pi / 2, False), (0.0, False), (0.0, True)]
fig, axes = plt.subplots(1, len(cases), figsize=(15, 5), sharey=True)
outcome = {}
for ax, (th, with_walls) in zip(axes, cases, strict=True):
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
    finish(ax, f"theta = {th / np.pi:.2f} pi, walls {'on' if with_walls else 'off'}\n"
               f"{res.status}, inside: {inside}")
fig.suptitle("(c) vertical stripe: the vertical field keeps the arm inside")
show(fig)
table([(f"{th / np.pi:.2f} pi", w, *o) for (th, w), o in outcome.items()],
      header=("theta", "walls", "success", "inside stripe", "status"))
