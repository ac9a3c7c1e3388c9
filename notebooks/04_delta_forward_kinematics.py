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
# # 04 - Forward kinematics of the Delta robot by convex programming (Section 2.5)
#
# Give the moving platform a fictitious weight, relax every lower arm into "at most its length"
# and let the platform fall: if the mechanism assembles and the three lower arms can hold the
# weight in tension, the lowest point of the convex feasible set is the assembled configuration.
# No initial guess is needed. `catenary_pin.delta` compares the convex answer with the classical
# three-sphere intersection (`analytic_forward`).
#
# The claims made below are checked by `tests/test_notebook_claims.py`.

# %%
import io
import time

import matplotlib.pyplot as plt
import numpy as np
from IPython.display import Image, Markdown, display

import catenary_pin.delta as delta
from catenary_pin.delta import (
    DEFAULT_DELTA,
    DeltaForwardProblem,
    analytic_forward,
    arm_tensions,
    delta_forward,
    sweep,
)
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
print(DEFAULT_DELTA)
r = delta_forward([0.2, 0.4, 0.1])
print(r.status, "platform", np.round(r.platform_position, 6),
      "analytic", np.round(analytic_forward(DEFAULT_DELTA, [0.2, 0.4, 0.1]), 6))
print("lower-arm tensions (duals of the arm cones):", np.round(r.arm_tension, 4))

# %% [markdown]
# ## Convex vs analytic over a sweep
#
# `sweep(n=6)` gives $6^3 = 216$ actuator triples in $[0, 0.6]^3$ rad (all with positive arm
# tensions for the default geometry). One `DeltaForwardProblem` is compiled once and re-solved.
# Every solve succeeds, and the convex and analytic platform positions agree to $10^{-6}$ m.

# %%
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

# %% [markdown]
# ## Why the platform must be locked
#
# The paper's program (23)-(29) keeps the platform horizontal ($z_1 = z_2 = z_3$) and its edges at
# most $d_{ij}$ long. As the module docstring explains, that is not rigid: the triangle may shrink,
# and the **yaw about the vertical axis stays free** (9 coordinates - 3 edges - 2 height equalities
# = 4 degrees of freedom, one more than the real Delta). At the assembly, the KKT conditions then
# need the horizontal arm forces to have zero moment about the vertical axis, a fourth equation on
# three tensions, which fails for non-symmetric angles: the optimum yaws a little and is not a
# configuration of the robot. `catenary_pin` replaces (25)-(29) by the linear equalities
# $P_i - P_1 = a_i - a_1$ (translation only); `lock_platform=False` reproduces the paper's
# version.

# %%
doc = delta.__doc__
print(doc[doc.index("Constraints (28)-(29)"):doc.index("catenary_pin therefore")])

# %% [markdown]
# The symmetric triple $[0.3, 0.3, 0.3]$ puts no moment about the vertical, and the paper's
# program succeeds there; at $[0.0, 0.3, 0.6]$ it does not, while the locked program does. Over
# the sweep the paper's formulation leaves some triples inadmissible.

# %%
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
      f"locked: {sum(x.success for x in results)}/{len(angles)}")

# %% [markdown]
# The yaw of the paper's optimum is small (about 0.1 degree for the default proportions, a few
# $10^{-5}$ m of platform error) but real: the optimum is not a pose of the mechanism.
#
# ## The arm-tension condition
#
# For the locked program the KKT conditions at the assembly $C$ read
# $\sum_i \lambda_i (C - c_i)/L_2 = -e_z$, $\lambda_i \ge 0$: the three lower arms hold a unit
# weight **in tension** (`arm_tensions`). Where a tension would have to be negative (an arm would
# have to push), the convex optimum is lower than the assembly with that arm slack, and the solver
# reports `inadmissible`. The map below fixes $\theta_3 = 0$ and varies $\theta_1, \theta_2$ over
# $[-0.3, 1.0]$ rad: colours are the smallest static tension, the black line is tension zero, dots
# are convex successes and crosses convex failures.

# %%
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
agree = int((ok[margin] == (T > 0)[margin]).sum())
print(f"convex success <=> positive tension at {agree}/{int(margin.sum())} grid points "
      f"(|tension| > 1e-3); {int(ok.sum())} successes, {int((~ok).sum())} failures")

# %% [markdown]
# ## The mechanism
#
# `run_scenario('delta', n=3)` runs a small sweep in a snake order; `plot_result` draws the base
# triangle, the upper and lower arms and the platform for a few of the triples.

# %%
show(plot_result(run_scenario("delta", n=3)))
