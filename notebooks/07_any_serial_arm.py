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
# # 07 - Beyond S-R-S: offset 7-DOF and 6-DOF arms from their URDFs
#
# The catenary method needs *nodes*: points of the chain at constant mutual distances. On an
# S-R-S arm they are where the axes meet three at a time. On an offset arm such as the Franka
# Panda they are S (axes 1-3 meet), E (axis 4's point nearest axis 3), W (axes 5 and 6 meet) and
# the tool point on axis 7: each pair is fixed in one link, so a position target is still an exact
# node chain. A full pose leaves the wrist on a circle about axis 7, searched over q7 with every
# sample solved in closed form. A 6-DOF arm (UR5, Kinova j2s6s200, Unitree z1) has finitely many
# solutions, all in closed form, and the field chooses among them.
#
# Below, each arm of example-robot-data is loaded by name on the frame we ask for, a random
# reachable pose is solved, and the answer is confirmed by Pinocchio FK on that frame.

# %%
import io

import matplotlib.pyplot as plt
import numpy as np
from IPython.display import Image, Markdown, display

import catenary_pin as cp


def show(fig, dpi=90):
    """Display a matplotlib figure as a PNG image and close it."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    display(Image(buf.getvalue()))


# %%
ARMS = [("panda", "panda_hand_tcp"), ("xarm7", "link_eef"), ("ur5", "tool0"),
        ("kinova", "j2s6s200_end_effector"), ("z1", "link06")]
rng = np.random.default_rng(4)
rows, solved = [], []
for name, frame in ARMS:
    robot = cp.load_robot(name, ee_frame=frame)
    target = robot.ee_pose(robot.random_configuration(rng))
    res = cp.IKSolver(robot).solve(target.translation, target.rotation)
    check = robot.ee_pose(res.q)  # Pinocchio FK of the answer, on the requested frame
    err = np.linalg.norm(check.translation - target.translation)
    rows.append((name, robot.kind, frame, res.status, f"{err:.1e}",
                 f"{1e3 * res.solve_time:.2f}"))
    solved.append((robot, res))
lines = ["| arm | structure | frame | status | FK position error (m) | solve (ms) |",
         "|---|---|---|---|---|---|"]
lines += ["| " + " | ".join(r) + " |" for r in rows]
display(Markdown("\n".join(lines)))

# %% [markdown]
# The node chains of the solutions: each arm's nodes (dots) joined by its links, the tool point
# last. The offset arms' links are the fixed distances S-E, E-W and W-tip; the 6-DOF arms' nodes
# are the feet of their consecutive axes' common perpendiculars.

# %%
fig = plt.figure(figsize=(12, 3.2))
for k, (robot, res) in enumerate(solved):
    ax = fig.add_subplot(1, len(solved), k + 1, projection="3d")
    P = robot.nodes(res.q)
    ax.plot(P[:, 0], P[:, 1], P[:, 2], "-o", color="tab:blue", ms=4)
    ax.scatter(*P[-1], color="tab:red", s=30)
    ax.set_title(robot.name, fontsize=9)
    span = np.ptp(P, axis=0).max() / 2 + 0.05
    mid = P.mean(axis=0)
    ax.set_xlim(mid[0] - span, mid[0] + span)
    ax.set_ylim(mid[1] - span, mid[1] + span)
    ax.set_zlim(max(0.0, mid[2] - span), mid[2] + span)
    ax.tick_params(labelsize=6)
show(fig)

# %% [markdown]
# A full pose of the Panda has one degree of redundancy, q7. The field's choice is the solution
# of least potential over the q7 samples; with `q_prev` the solution nearest the previous
# configuration wins instead, which is what tracking needs. Here the same pose is solved once
# with the default field and once near a given configuration.

# %%
panda = cp.load_robot("panda")
solver = cp.IKSolver(panda)
q_true = panda.random_configuration(np.random.default_rng(9))
M = panda.ee_pose(q_true)
by_field = solver.solve(M.translation, M.rotation)
near = solver.solve(M.translation, M.rotation, q_prev=q_true)
display(Markdown(
    f"default field: q7 = {panda.chain_angles(by_field.q)[6]:.3f} rad; near `q_prev`: "
    f"q7 = {panda.chain_angles(near.q)[6]:.3f} rad (the configuration itself had "
    f"{panda.chain_angles(q_true)[6]:.3f}); both confirmed by FK to "
    f"{max(by_field.position_error, near.position_error):.1e} m"))
