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
# # 02 - The arm on a cart: horizontal field modes and concavity (Section 4.2.1, Figure 20)
#
# The `cart9` robot is a planar 7-link arm on a cart that moves along $x$; the whole arm turns
# about a vertical axis. The field acts in the (rotating) vertical plane of the arm: its vertical
# component sets the **concavity** (`up`: the chain sags below the chord base-target; `down`: it
# arches above), its horizontal component (`forward`, `none`, `backward`) leans the arm. The cart
# weight $\gamma_K$ keeps the cart near the centre of its track.
#
# `run_scenario('cart', ...)` moves the end effector from $(30, 0, 10)$ to $(20, 20, 30)$ in 50
# steps, one convex solve per step. By default the nodes stay above the track plane (the paper's
# (18), $z_i \ge 0$). A sagging chain then presses on that floor: the solver completes such runs
# by holding a node where the chain meets the floor (every mode passes with the floor on), but the
# `up` runs here are made with `floor=False` to show the shape the field alone gives.
#
# The claims made below are checked by `tests/test_notebook_claims.py`.

# %%
import io
import time

import matplotlib.pyplot as plt
import numpy as np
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
MODES = ("forward", "none", "backward")
CONCAVITIES = ("up", "down")
runs = {}
t0 = time.perf_counter()
for h in MODES:
    for c in CONCAVITIES:
        runs[h, c] = run_scenario("cart", horizontal=h, concavity=c, floor=(c == "down"))
print(f"6 runs of {len(runs['none', 'up'].steps)} steps in {time.perf_counter() - t0:.1f} s")

# %% [markdown]
# ## Shape numbers of the final poses
#
# From each result's `.summary`: `signed_area` (area between the node polyline and the chord
# base-target in the arm plane, positive when the chain sags), `mean_offset` (mean signed distance
# of the nodes from the chord, positive above), the final `cart_position`, and `max_plane_offset`
# (how far any node leaves the vertical plane through the turn axis: zero up to rounding).

# %%
rows = []
for (h, c), r in runs.items():
    sm = r.summary
    rows.append((h, c, f"{sm['succeeded']}/{sm['steps']}", sm["signed_area"], sm["mean_offset"],
                 sm["cart_position"], sm["max_plane_offset"]))
table(rows, header=("horizontal", "concavity", "succeeded", "signed_area", "mean_offset",
                    "cart_position", "max_plane_offset"))

# %% [markdown]
# Every step of the six runs succeeds and the arm stays in its vertical plane. Concavity `up`
# gives a positive area and a negative mean offset (the chain sags below the chord), `down` the
# opposite signs (it arches above). The horizontal mode moves the cart: its final position is
# ordered `forward` > `none` > `backward`, for both concavities.

# %% [markdown]
# ## Figure 20: final poses in the vertical arm plane
#
# Coordinates in the plane of the arm: $u$ is the horizontal distance from the turn axis (towards
# the end effector), $v$ the height. Both concavities are overlaid in each panel; the dashed line
# is the chord from the turn-axis node to the target.

# %%
def plane_coords(nodes):
    nodes = np.asarray(nodes)
    d = nodes - nodes[0]
    horiz = d[-1, :2] / np.linalg.norm(d[-1, :2])
    return np.c_[d[:, :2] @ horiz, nodes[:, 2]]


fig, axes = plt.subplots(1, 3, figsize=(13, 5), sharey=True)
for ax, h in zip(axes, MODES, strict=True):
    for c, colour in zip(CONCAVITIES, ("tab:blue", "tab:orange"), strict=True):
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
show(fig)

# %% [markdown]
# ## The whole motion in 3-D (Figure 21 (d))
#
# `plot_result` draws the stroboscopic view of one run: the cart track (thick grey), the first
# (black) and last (blue) poses and the straight target path (red, dashed).

# %%
show(plot_result(runs["none", "up"], poses=10,
                 title="cart9, no horizontal field, concavity up: 51 exact solves"))
