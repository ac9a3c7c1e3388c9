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
# # 06 - Where to put the robot: base placement from a reachability map
#
# A *reachability map* (Zacharias et al. 2007) stores, for every voxel of the space around the
# arm, which of a fixed set of tool attitudes the arm can take there. Its *reachability index*
# is the fraction reached. Here the PA-10 gets a coarse map: 15 cm voxels over the ball it can
# reach about its shoulder, and 20 attitudes per voxel whose tool axis points straight down
# (spun about that axis, 18 degrees apart), the attitudes of top-down picking. Each of the
# voxel x attitude pairs is solved by the batch kernel and confirmed by Pinocchio FK.
#
# With the map, placing the base is a lookup, as in an inverse reachability map (Vahrenkamp et
# al. 2013): for each candidate base on the floor, the task poses are expressed in the robot's
# frame and looked up (their voxel, the nearest attitude of the map). The candidates are ranked
# by the fraction of the task reachable, and the best few are then checked by solving exactly.

# %%
import io
import time

import numpy as np
from IPython.display import Image, Markdown, display
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from catenary_pin.reach import base_placement, compute_map
from catenary_pin.viz import plot_slices


def show(fig, dpi=90):
    """Display a matplotlib figure as a PNG image."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight")
    display(Image(buf.getvalue()))


# %% [markdown]
# ## The map
#
# `workers=0` solves in this process; leave it out to use a local Dask cluster of one worker
# process per CPU, or pass `scheduler="tcp://HOST:PORT"` for a running cluster. The map is the
# same bit for bit in every case.

# %%
t0 = time.perf_counter()
m = compute_map("pa10", resolution=0.15, orientations=20, tool_axis=(0, 0, -1), workers=0)
elapsed = time.perf_counter() - t0
display(Markdown(
    f"{len(m.centers)} voxels x {len(m.orientations)} attitudes = {m.poses} poses in "
    f"{elapsed:.1f} s; {100 * m.reachable_fraction:.1f} % of them reachable, "
    f"{100 * np.mean(m.reachability > 0):.1f} % of the voxels reach at least one."))
show(plot_slices(m))

# %% [markdown]
# The slices cut through the shoulder (red cross); the dashed circle is the reach. The index is
# 0 or 1 everywhere: spinning the tool about its own axis is a turn of joint 7, whose limits
# (+-255 degrees) cover the whole circle, so a voxel reaches all 20 spins or none. Around the
# shoulder the elbow cannot fold far enough (joint 4 stops at 137 degrees), and low down the
# wrist cannot point down from below (joint 2 stops at 94 degrees).
#
# ## The task
#
# Twelve top-down picks on a 60 x 40 cm table top, 0.45 m above the floor, centred at
# (1.2, 0.4) in the world. The robot's base frame is on the floor.

# %%
rng = np.random.default_rng(6)
n_tasks = 12
xy = np.column_stack([rng.uniform(0.9, 1.5, n_tasks), rng.uniform(0.2, 0.6, n_tasks)])
spin = rng.uniform(-np.pi, np.pi, n_tasks)
tasks = np.tile(np.eye(4), (n_tasks, 1, 1))
for t in range(n_tasks):
    c, s = np.cos(spin[t]), np.sin(spin[t])
    tasks[t, :3, :3] = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ np.diag(
        [1.0, -1.0, -1.0])  # tool z axis down, spun about it
    tasks[t, :3, 3] = [xy[t, 0], xy[t, 1], 0.45]

# %% [markdown]
# ## Ranking the floor
#
# Candidate bases every 10 cm on a 2.4 x 2.0 m patch of floor, with four base headings. The
# table itself is not excluded here: a real layout would drop the candidates under it.

# %%
gx, gy = np.arange(0.0, 2.41, 0.1), np.arange(-0.6, 1.41, 0.1)
floor = np.array([(x, y) for x in gx for y in gy])
yaws = np.radians([0.0, 90.0, 180.0, 270.0])
t0 = time.perf_counter()
ranked = base_placement(m, tasks, floor, yaws=yaws)
lookup_time = time.perf_counter() - t0
display(Markdown(
    f"{len(ranked.score)} candidates x {n_tasks} task poses looked up in "
    f"{1e3 * lookup_time:.0f} ms. Best five:\n\n```\n{ranked.table(5)}\n```"))

# %% [markdown]
# Many bases tie at 100 %: the ranking breaks ties by the mean index of the voxels the task
# falls in, then keeps the candidate order. The four headings of one base score alike because
# joint 1 turns the whole arm about the vertical through the shoulder (+-177 degrees): for the
# PA-10 the heading hardly matters, the distance to the task does. The map of the best score per
# base shows it: a ring of good bases around the table.

# %%
best = np.zeros((len(gx), len(gy)))
for b, score in zip(ranked.bases, ranked.score, strict=True):
    i, j = int(round(b[0] / 0.1)), int(round((b[1] + 0.6) / 0.1))
    best[i, j] = max(best[i, j], score)
fig = Figure(figsize=(6.4, 4.8))
FigureCanvasAgg(fig)
ax = fig.subplots()
im = ax.imshow(best.T, origin="lower", cmap="viridis", vmin=0, vmax=1,
               extent=(gx[0] - 0.05, gx[-1] + 0.05, gy[0] - 0.05, gy[-1] + 0.05))
ax.plot(xy[:, 0], xy[:, 1], "x", color="tab:red", label="task poses (top view)")
b0 = ranked.best[0]
ax.plot([b0[0]], [b0[1]], "o", mfc="none", mec="white", ms=12, mew=2, label="best base")
ax.set_xlabel("x (m)")
ax.set_ylabel("y (m)")
ax.set_title("fraction of the task reachable, best heading per base")
ax.legend(loc="upper left", fontsize=8)
fig.colorbar(im, ax=ax)
show(fig)

# %% [markdown]
# ## Checking the best candidates by solving
#
# A lookup is as good as the map: the nearest voxel centre is up to 7.5 cm from a task point
# and the nearest attitude up to 9 degrees away. `solve=True` solves the task poses from each
# candidate base with the batch kernel instead (every answer confirmed by Pinocchio FK).

# %%
top = ranked.bases[:5]
rows = []
for b, yaw, score in zip(top, ranked.yaws[:5], ranked.score[:5], strict=True):
    exact = base_placement(m, tasks, b[None], yaws=[yaw], solve=True)
    rows.append(f"| ({b[0]:.1f}, {b[1]:.1f}) | {np.degrees(yaw):.0f} | {100 * score:.0f} % | "
                f"{100 * exact.score[0]:.0f} % |")
display(Markdown("| base | heading (deg) | lookup | solved |\n|---|---|---|---|\n"
                 + "\n".join(rows)))

# %% [markdown]
# The lookup ranks bases in milliseconds; the exact solve confirms (or corrects) the few that
# matter. A finer map (2 cm, 200 attitudes: about $10^8$ poses) is the job for a Dask cluster:
# `python -m catenary_pin.reach pa10 --resolution 0.02 --orientations 200 --out pa10.npz
# --scheduler tcp://HOST:PORT`.
