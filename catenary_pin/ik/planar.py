"""Planar chains (Section 4.1): the node problem in the motion plane's coordinates."""

from __future__ import annotations

import math
import time
from functools import partial

import numpy as np
import pinocchio as pin

from catenary_pin.decode.angles import within
from catenary_pin.decode.planar import planar_angles
from catenary_pin.errors import InvalidArgumentError
from catenary_pin.ik import result as st
from catenary_pin.ik.context import SolveContext, slots
from catenary_pin.ik.result import IKResult
from catenary_pin.nodes.chain_angles import nearest_angles, planar_arm_angles
from catenary_pin.nodes.chain_stage import STAGE_BACKEND, constrained_stage, warm_kernels
from catenary_pin.nodes.equilibrium import TAUT
from catenary_pin.nodes.fields import (
    auxiliary_forces,
    common_field,
    pull_direction,
    remark2_forces,
)
from catenary_pin.nodes.shape import NodeSolution, ProblemShape

_NO_LOCAL = (np.zeros((0, 2)), np.zeros(0), np.zeros((0, 2, 2)), np.zeros((0, 2)))
_F64 = np.dtype(np.float64)


def stage_arrays(hs, local):
    """The half-spaces (stacked world normals, padded to 3-D, and offsets) and the local
    constraints' arrays, as :func:`~catenary_pin.nodes.chain_stage.constrained_stage` takes
    them."""
    hs_n = np.zeros((len(hs), 3))
    hs_o = np.empty(len(hs))
    for i, h in enumerate(hs):
        n = h.normal
        hs_n[i, : len(n)] = n
        hs_o[i] = h.offset
    if local is None:
        loc = _NO_LOCAL
    else:
        loc = (np.ascontiguousarray(local.ball_center, dtype=float),
               np.ascontiguousarray(local.ball_radius, dtype=float),
               np.ascontiguousarray(local.plane_normal, dtype=float),
               np.ascontiguousarray(local.plane_offset, dtype=float))
    return hs_n, hs_o, loc


class _Consts:
    """What :func:`fast_admissible` reads of a context and a field that does not change from
    solve to solve (the lengths' sums, the held nodes; the field's node rows while the same
    field comes back)."""

    def __init__(self, ctx: SolveContext, lengths, common, fixed):
        self.lengths = np.ascontiguousarray(lengths, dtype=float)
        m = len(self.lengths) + 1
        self.total = float(self.lengths.sum())
        self.inner = max(0.0, 2 * float(self.lengths.max()) - self.total)
        self.held = np.zeros(m, dtype=np.bool_)
        self.held[0] = self.held[m - 1] = True
        for k in fixed:
            self.held[k] = True
        self.free = [i for i in range(m) if not self.held[i]]
        self.fixed = tuple(sorted(fixed))
        self.fixed_keys = tuple(fixed)  # as given: the common case of the check below
        self.alpha = ctx.options.alpha
        self.set_field(common)

    def set_field(self, common) -> None:
        """The field's node rows (``alpha`` times the common field) and whether they pull."""
        m = len(self.lengths) + 1
        self.src = common  # the object given: the same object skips the comparison
        self.common = np.array(common, dtype=float)
        self.cf = np.ascontiguousarray(self.alpha * common_field(m, common))
        self.ok = bool(np.any(self.cf[self.free] if np.ndim(common) == 2 else common))

    def fits_fixed(self, fixed) -> bool:
        keys = tuple(fixed)
        return keys == self.fixed_keys or self.fixed == tuple(sorted(keys))

    def fits_field(self, common) -> bool:
        return same_field(common, self.src, self.common)

    def fits(self, common, fixed) -> bool:
        return self.fits_fixed(fixed) and self.fits_field(common)


def same_field(common, src, values) -> bool:
    """Whether the field ``common`` is the one cached from ``src`` with the numbers ``values``:
    the same read-only object, or equal numbers."""
    if common is src and frozen(common):
        return True
    return np.shape(common) == values.shape and bool(np.all(common == values))


def frozen(a) -> bool:
    """Whether ``a`` is a read-only array that owns its data (the strategies' own field
    vectors): the same object then has the same numbers."""
    return type(a) is np.ndarray and not a.flags.writeable and a.base is None


def _consts(cache: dict, ctx, lengths, common, fixed) -> _Consts:
    c = cache.get("consts")
    if c is None or not c.fits_fixed(fixed):
        c = cache["consts"] = _Consts(ctx, lengths, common, fixed)
    elif not c.fits_field(common):
        c.set_field(common)
    return c


def _local_arrays(local):
    """The local constraints' arrays as :func:`~catenary_pin.nodes.chain_stage.constrained_stage`
    takes them (float64, C-contiguous; no copy when they are already)."""
    out = []
    for a in (local.ball_center, local.ball_radius, local.plane_normal, local.plane_offset):
        if not (type(a) is np.ndarray and a.dtype == _F64 and a.flags.c_contiguous):
            a = np.ascontiguousarray(a, dtype=float)
        out.append(a)
    return tuple(out)


def _stage_arrays(cache: dict, hs, local):
    """:func:`stage_arrays`, the half-spaces' part kept while the same objects come back."""
    key = cache.get("hs_key")
    if key is not None and len(key) == len(hs) and all(a is b for a, b in zip(key, hs,
                                                                                  strict=True)):
        hs_n, hs_o = cache["hs"]
        if local is None:
            return hs_n, hs_o, _NO_LOCAL
        return hs_n, hs_o, _local_arrays(local)
    out = stage_arrays(hs, local)
    cache["hs_key"] = tuple(hs)
    cache["hs"] = out[:2]
    return out


def fast_admissible(ctx: SolveContext, lengths, common, base, target, fixed, frame, hs, local,
                    cache=None):
    """The admissibility loop of :meth:`SolveContext.admissible` for a fixed base and an exact
    target without the convex solver: each solve is the chain's dual when its optimum meets the
    constraints (no held intermediate node), else the certified active-set dual, both in
    one compiled call (:func:`~catenary_pin.nodes.chain_stage.constrained_stage`). ``frame``:
    ``(T, origin)``, world -> problem coordinates; ``cache``: a dict the caller keeps (what
    does not change between its solves). Returns ``(solution, beta, solves)`` when it settles
    the loop with an admissible solution; None for everything else (an uncertified solve, a link
    still slack after Remark 2, a geometric early exit): then the caller runs the full loop,
    whose convex solver and held-node search decide."""
    t0 = time.perf_counter()
    o = ctx.options
    cache = {} if cache is None else cache
    c = _consts(cache, ctx, lengths, common, fixed)
    lengths = c.lengths
    m = len(lengths) + 1
    d = len(base)
    dist = math.dist(target, base)
    if dist < c.inner - ctx.eps or (not fixed and not dist <= c.total * (1 + 1e-12)):
        return None
    if not c.ok:
        return None  # the full loop raises the error
    P = np.zeros((m, d))
    P[0], P[m - 1] = base, target
    for k, p in fixed.items():
        P[k] = p
    hs_n, hs_o, loc = _stage_arrays(cache, hs, local)
    T, origin = frame
    nodes = np.empty((m, d))
    slack = np.empty(m - 1)
    aux = r2 = None
    solves = 0
    for k, name in enumerate(("proposition4", "remark2")):
        if k == 1:
            r2 = remark2_forces(m, base, target) if m >= 6 else None
            if r2 is None or not np.any(r2):
                break
        beta = 0.0 if k == 0 else o.beta_step
        while beta <= o.beta_max + 1e-12:
            if beta == 0.0:
                field = c.cf
            else:
                if aux is None:
                    aux = auxiliary_forces(m, base, target, pull_direction(common, c.free),
                                           lengths)
                field = c.cf + beta * o.alpha * (aux if r2 is None else aux + r2)
            try:
                code = constrained_stage(field, c.held, P, lengths, hs_n, hs_o, T, origin, *loc,
                                         not fixed, nodes, slack)
            except ZeroDivisionError:  # a link's tension exactly zero: not certified here
                return None  # the caller's convex solve (Clarabel) settles the target
            if code != TAUT:
                return None
            solves += 1
            if slack.max() <= ctx.eps:
                objective = float((field[1:-1] * nodes[1:-1]).sum())
                sol = NodeSolution("optimal", nodes, slack, 0.0, objective,
                                   time.perf_counter() - t0, STAGE_BACKEND,
                                   stage="common" if beta == 0.0 else name)
                return sol, beta, solves
            beta = o.beta_step if beta == 0.0 else 2 * beta
    return None


class _FinishConsts:
    """What :func:`fast_finish` reads of a context, computed once: the prismatic snap and
    whether the chain values of a configuration are the decoded values themselves (no
    continuous joint)."""

    def __init__(self, ctx: SolveContext):
        r = ctx.robot
        self.slack = 1e-7 * max(1.0, r.structure.reach)
        self.q0 = np.asarray(ctx.zero.q0, dtype=float)
        self.direct = not bool(r._chain_slots()[1].any())
        self.model, self.data, self.frame = r.model, ctx.data, r.ee_frame_id


def _finish_consts(ctx: SolveContext) -> _FinishConsts:
    fc = ctx.__dict__.get("_fast_finish")
    if fc is None:
        fc = ctx.__dict__["_fast_finish"] = _FinishConsts(ctx)
    return fc


def fast_finish(ctx: SolveContext, angles, prev, nodes, position, sol, beta, solves):
    """:meth:`SolveContext.finish` for a position target, when its answer is a success
    confirmed by Pinocchio FK without a polish; anything else is :meth:`SolveContext.finish`
    itself (same checks, same messages)."""
    r, o = ctx.robot, ctx.options
    if not o.joint_limits or r.approximate or ctx.node_constraints:
        return ctx.finish(angles, prev, nodes, position, None, sol, beta, solves)
    fc = _finish_consts(ctx)
    if prev is None:
        ref = fc.q0
    elif type(prev) is np.ndarray and prev.dtype == _F64:
        ref = prev
    else:
        ref = np.asarray(prev, dtype=float)
    a = nearest_angles(angles, ref, ctx.lo, ctx.hi, ctx.revolute, fc.slack)
    q = r.configuration(a)
    pin.framesForwardKinematics(fc.model, fc.data, q)
    pos_err = math.dist(fc.data.oMf[fc.frame].translation, position)
    # the chain values of q: the decoded ones, unless a continuous joint stores (cos, sin)
    chain = a if fc.direct else r.chain_angles(q)
    if not (pos_err <= ctx.pos_tol and within(chain, ctx.lo, ctx.hi)):
        return ctx.finish(angles, prev, nodes, position, None, sol, beta, solves)
    extras = {"node_solution": nodes if nodes is not None else sol.nodes}
    if sol.stage:
        extras["admissibility"] = {"stage": sol.stage, "held": dict(sol.held or {})}
    return st.compiled_success(
        q=q, nodes=partial(r.nodes, q.copy()), position_error=pos_err, orientation_error=0.0,
        link_slack=sol.link_slack, error_bound=len(r.structure.link_lengths) * ctx.eps,
        beta=beta, solves=solves, backend=sol.backend, extras=extras)


def plane_reference(ctx: SolveContext, arm_axes: np.ndarray, uv0: np.ndarray):
    """Link directions at the neutral configuration and the axis signs about the plane normal:
    the references of :func:`~catenary_pin.decode.planar.planar_angles`."""
    d0 = np.diff(uv0, axis=0)
    return np.arctan2(d0[:, 1], d0[:, 0]), np.sign(arm_axes @ ctx.robot.structure.plane.normal)


class PlanarStrategy:
    """Targets in the plane (2 plane coordinates, or a 3-D point on it), with an optional attitude
    about the plane normal (Remark 4: it holds the last-but-one node)."""

    field_dim = 2

    def __init__(self, ctx: SolveContext):
        self.ctx = ctx
        plane = ctx.robot.structure.plane
        self.phi0, self.signs = plane_reference(ctx, ctx.zero.axes, plane.to_plane(ctx.zero.nodes))
        self._shapes: set = set()  # shapes whose convex problem is built
        self._cache: dict = {}  # what the compiled path keeps between solves
        self._base = np.zeros(2)
        self.phi0 = np.ascontiguousarray(self.phi0, dtype=float)
        self.signs = np.ascontiguousarray(self.signs, dtype=float)
        warm_kernels()
        # world -> plane coordinates, for the compiled constrained solve
        self.frame = (np.ascontiguousarray(np.stack([plane.ex, plane.ey], axis=1)),
                      np.ascontiguousarray(plane.origin, dtype=float))

    def held_points(self, position, rotation) -> dict[str, np.ndarray]:
        p = position if len(position) == 3 else self.ctx.robot.structure.plane.to_world(position)
        return {"target": p}

    def field(self, field) -> np.ndarray:
        """The solve's field, else the option's, else :math:`\theta`'s; a vector, or one row
        per node in plane coordinates (Remark 1)."""
        o = self.ctx.options
        if field is not None:
            return field
        if self.ctx.option_field is not None:
            return self.ctx.option_field
        theta = np.pi / 2 if o.theta is None else o.theta
        f = self.__dict__.get("_theta_field")
        if f is None or f[0] != theta:  # kept: the same object lets the compiled path skip work
            f = self._theta_field = (theta, np.array([np.cos(theta), np.sin(theta)]))
            f[1].flags.writeable = False
        return f[1]

    def _last_node(self, target, rotation):
        """Remark 4: an attitude fixes the last link, hence the last-but-one node (plane coords).

        A planar chain can only turn its end effector about the plane normal: ``rotation`` must
        be the neutral attitude turned about it; returns None when it is not."""
        ctx = self.ctx
        plane = ctx.robot.structure.plane
        rel = rotation @ ctx.zero.ee.rotation.T
        if np.linalg.norm(rel @ plane.normal - plane.normal) > ctx.options.orientation_tolerance:
            return None
        d = rel @ (ctx.zero.nodes[-1] - ctx.zero.nodes[-2])
        return target - np.array([d @ plane.ex, d @ plane.ey])

    def solve(self, position, rotation, prev, field, local, hs) -> IKResult:
        if field is not None:
            field = self.ctx.check_field(field, self.field_dim)
        ctx = self.ctx
        s = ctx.robot.structure
        plane = s.plane
        o = ctx.options
        if len(position) == 3:
            off = float((position - plane.origin) @ plane.normal)
            if abs(off) > ctx.pos_tol:
                return ctx.fail(st.INFEASIBLE, f"target is {off:.4g} off the motion plane: "
                                "no configuration of a planar chain reaches it", prev)
            target = plane.to_plane(position)
        else:
            target = position
        m = s.n_nodes
        fixed = {}
        if rotation is not None:
            if o.target_mode != "equal" or m < 3:
                raise InvalidArgumentError("rotation", "a planar attitude needs an exact target "
                                           "and at least two links")
            last = self._last_node(target, rotation)
            if last is None:
                return ctx.fail(st.INFEASIBLE, "attitude is not a rotation about the motion "
                                "plane's normal: no planar configuration has it", prev)
            fixed = {m - 2: last}
        fast = None
        if (ctx.backend.closed_forms and o.target_mode == "equal" and m > 3
                and not ctx.node_constraints and not ctx.robot.approximate):
            key = (tuple(fixed), slots(len(hs)), local is not None)
            if key not in self._shapes:
                # the convex problem of the shape stays built (once), for the solves the
                # compiled path hands over
                ctx.problem(ProblemShape(2, tuple(ctx.lengths), target=o.target_mode,
                                         fixed=key[0], n_halfspaces=key[1],
                                         obstacle_slots=key[2]))
                self._shapes.add(key)
            fast = fast_admissible(ctx, ctx.lengths, self.field(field), self._base, target,
                                   fixed, self.frame, hs, local, self._cache)
        if fast is not None:
            sol, beta, solves = fast
            goal = plane.to_world(target)
            sol.nodes[-1] = target
            nodes_w = plane.to_world(sol.nodes)
            angles = planar_arm_angles(sol.nodes, self.phi0, self.signs)
            if rotation is None:
                return fast_finish(ctx, angles, prev, nodes_w, goal, sol, beta, solves)
            return ctx.finish(angles, prev, nodes_w, goal, rotation, sol, beta, solves)
        else:
            shape = ProblemShape(2, tuple(ctx.lengths), target=o.target_mode,
                                 fixed=tuple(fixed), n_halfspaces=slots(len(hs)),
                                 obstacle_slots=local is not None)
            prob = ctx.problem(shape)
            ctx.set_constraints(prob, local, hs, plane=plane)
            hint = None if prev is None else (  # held-node candidates when tracking
                lambda: plane.to_plane(ctx.robot.nodes(ctx.robot.configuration(prev))))
            sol, beta, solves = ctx.admissible(prob, self.field(field), np.zeros(2), target,
                                               hint, soft_weight=o.soft_weight, fixed=fixed)
            res = ctx.from_solution(sol, beta, solves, prev)
            if res is not None:
                return res
        if o.target_mode == "equal":
            sol.nodes[-1] = target
        angles = planar_angles(sol.nodes, self.phi0, self.signs)
        goal = plane.to_world(sol.nodes[-1] if o.target_mode == "soft" else target)
        out = ctx.finish(angles, prev, plane.to_world(sol.nodes), goal, rotation, sol, beta,
                         solves)
        if len(sol.nodes) == 3 and local is None and (not out.success or prev is not None):
            out = self._other_elbow(out, sol, prev, goal, rotation, beta, solves, hs)
        return out

    def _other_elbow(self, out, sol, prev, goal, rotation, beta, solves, hs) -> IKResult:
        """A two-link arm has two elbows for a target, mirror images about the base-target line.
        The mirror elbow is taken when the field's side fails (outside the limits), or, with
        ``q_prev``, when the field's side would flip the elbow (a jump of more than 0.25 rad)
        and the mirror, inside the limits and half-spaces, moves the joints less than half as
        much."""
        ctx = self.ctx
        plane = ctx.robot.structure.plane
        if out.success:
            step0 = float(np.max(np.abs(ctx.robot.chain_angles(out.q) - prev)))
            if step0 <= 0.25:
                return out
        else:
            step0 = np.inf
        b, e, t = sol.nodes
        u = (t - b) / max(np.linalg.norm(t - b), 1e-300)
        mirror = b + 2 * ((e - b) @ u) * u - (e - b)
        nodes = np.array([b, mirror, t])
        if hs and max(float(h.values(plane.to_world(mirror))) for h in hs) > ctx.pos_tol:
            return out
        alt = ctx.finish(planar_angles(nodes, self.phi0, self.signs), prev,
                         plane.to_world(nodes), goal, rotation, sol, beta, solves)
        if not alt.success:
            return out
        if prev is None:
            alt.extras["mirrored_elbow"] = True
            return alt
        step = float(np.max(np.abs(ctx.robot.chain_angles(alt.q) - prev)))
        if step >= 0.5 * step0:
            return out
        alt.extras["continuity"] = {"field_step": step0, "step": step, "mirrored_elbow": True}
        alt.message = (f"continuity: the field's elbow side would move a joint by {step0:.3g} "
                       f"rad; the mirror elbow moves it by {step:.3g}")
        return alt
