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
# # 01 - A planar 7-link arm among obstacles (Section 4.1, Figures 18 and 19)
#
# The bundled `planar7` robot has seven links of length 10, its base at the origin, and starts with
# the end effector at $(10, 45)$. The common field is $(\cos\theta, \sin\theta)$ with
# $\theta = 5\pi/8$, which gives the chain a concavity towards the fourth quadrant. Two grey boxes
# are obstacles, three half-planes (red lines) bound the admissible region.
#
# An operator script of moves from {stand by, N, E, S, W, NE, SE, SW, NW} (step 0.75) drives the
# end effector. Each step is **one convex solve** with the local linear constraints (47)-(48) built
# from the current configuration: a link near an obstacle must not cross the line parallel to it
# through the closest obstacle point. `catenary_pin.track.planar.run` plays the default script.
#
# The claims made below are checked by `tests/test_notebook_claims.py`.

# %%
import io
import time
from collections import Counter

import matplotlib.pyplot as plt
import numpy as np
from IPython.display import Image, Markdown, display

from catenary_pin.track.planar import DEFAULT_MOVES, run
from catenary_pin.viz import planar_figure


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
t0 = time.perf_counter()
result = run()  # the default scene and operator script
elapsed = time.perf_counter() - t0
print(f"{len(result.steps)} steps in {elapsed:.1f} s")
print("moves:", dict(Counter(DEFAULT_MOVES)))

# %% [markdown]
# ## Summary of the run

# %%
s = result.summary
keys = ["steps", "succeeded", "failed", "partial", "blocked", "min_obstacle_distance",
        "min_interpolated_distance", "max_halfspace_violation", "steps_with_active_planes",
        "max_position_error", "solve_time_median_s", "problems_built"]
table([(k, s[k]) for k in keys])

# %% [markdown]
# Every step is safe: the independent coal check (link capsules of radius 0.5 against the boxes,
# also along the joint-space motion between two steps) keeps a positive distance, and every node
# stays inside the half-planes (negative violation). The solver compiles only a couple of problem
# shapes and re-solves them with new parameter values.

# %% [markdown]
# ## Stroboscopic view with the local constraints of a busy step
#
# `planar_figure` draws the start pose (black), every 6th pose (grey), the final pose (blue), the
# end-effector path (green), and, for one step, its plane constraints (magenta) on the
# configuration they were built from (cyan), as in Figure 19. We pick the last step with the most
# plane constraints.

# %%
planes = [sum(c["kind"] == "plane" for c in st["active_constraints"]) for st in result.steps]
busy = len(planes) - 1 - int(np.argmax(planes[::-1]))
print(f"step {busy} ({result.steps[busy]['move']}) has {planes[busy]} plane constraints")
for c in result.steps[busy]["active_constraints"]:
    print(f"  link {c['link']} vs obstacle {c['obstacle']}: distance {c['distance']:.3f}, "
          f"normal {np.round(c['normal'], 3).tolist()}")
show(planar_figure(result, constraints_step=busy))

# %% [markdown]
# ## Proposition 5: steps that cannot be made in full
#
# When the full step would be unsafe (or the convex program is infeasible), the target
# $x' + \delta(x_E - x')$ is tried for $\delta = 1, 1/2, 1/4, \dots$ and the first safe solution
# is kept (status `partial`, `reached_fraction` $= \delta$). Proposition 5 guarantees a feasible
# problem for $\delta$ small enough; $\delta = 0$ means the arm stood still (the move was blocked).
# The next step starts from where the arm *is*.

# %%
partial = [st for st in result.steps if st["status"] == "partial"]
table([(st["index"], st["move"], st["reached_fraction"], st["min_distance"]) for st in partial],
      header=("step", "move", "reached fraction", "min distance"))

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
show(fig)

# %% [markdown]
# The blocked steps are the NW/W moves that push the arm against the lower box: the arm stops
# about 0.002 from it and waits until the operator's commands lead away.
