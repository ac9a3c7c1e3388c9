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
# # 03 - PA-10 follows an ellipse with constant attitude (Section 4.2.2, Figures 22 and 23)
#
# The PA-10 is a spherical-revolute-spherical (S-R-S) arm. With the end-effector attitude fixed
# (Z-Y-Z Euler angles $[0, \pi/2, 0]$: the tool axis points along world $+x$) the wrist centre is
# fixed too, and the only free node of the convex program is the elbow. The end effector runs once
# around an ellipse in the vertical plane in front of the shoulder (240 samples, the last one back
# at the first target); each sample is one solve, warm-started by the previous configuration only
# to pick the branch.
#
# The claims made below are checked by `tests/test_notebook_claims.py`.

# %%
import io
import time

import matplotlib.pyplot as plt
import numpy as np
import pinocchio as pin
from IPython.display import Image, Markdown, display

from catenary_pin.track import run_scenario
from catenary_pin.viz import plot_result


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
result = run_scenario("ellipse", robot="pa10")
print(f"{len(result.steps)} steps in {time.perf_counter() - t0:.1f} s")
sm = result.summary
table([(k, sm[k]) for k in ("steps", "succeeded", "failed", "max_position_error",
                            "max_orientation_error", "max_joint_step", "closure_joint",
                            "closure_position", "solve_time_median_s")])

# %% [markdown]
# ## Stroboscopic view (Figure 22)
#
# Grey: intermediate poses; black/blue: first and last pose (the same: the loop closes); orange
# arrows: the tool axis, constant along the path.

# %%
show(plot_result(result, poses=16))

# %% [markdown]
# ## Joint trajectories: continuity and closure
#
# The solver has no cost on joint motion, yet the joint values vary smoothly: the largest change
# between two samples is about 0.02 rad, and after one turn the configuration is the starting one
# (the method is global: the same target gives the same configuration).

# %%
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

# %% [markdown]
# ## Forward-kinematics errors
#
# Recomputed here with Pinocchio, independently of the solver's own check: position and attitude
# errors of every sample. Both stay below $10^{-7}$.

# %%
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
