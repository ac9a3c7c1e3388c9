"""Property-based fuzz suite of the public API (the reliability rules).

Rules checked, for every supported robot:

* bad input (NaN/inf, wrong shapes or types, non-rotations, non-positive lengths, unknown names,
  missing or malformed URDF files, unsupported structures) raises a subclass of
  :class:`catenary_pin.CatenaryError` whose message names the argument; no other exception type
  escapes;
* a valid target returns a result: success only when Pinocchio FK (recomputed here) confirms it
  inside the joint limits, otherwise a known status and a message; a target beyond the reach is
  never a success and is reported ``infeasible``.

Case counts. Each property is a hypothesis-decorated inner function run from a plain test
function, which counts the cases (``COUNTS``), prints the count (seen with ``-s``) and emits it as
a :class:`FuzzCaseCount` warning, which pytest lists in its default "warnings summary" (no ``-s``
needed). The last test of the file, ``test_zz_case_counts``, warns the per-property table and the
total once more.
"""

from __future__ import annotations

import math
import time
import traceback
import warnings
from collections import Counter
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

import catenary_pin as cp
import catenary_pin.obstacles as co
from catenary_pin import delta as dl
from catenary_pin.ik.result import STATUSES
from catenary_pin.robots.model import _ERD_ALIASES, example_robot_data_dir
from catenary_pin.track import run_scenario

REAL = Path(__file__).resolve().parents[1].parent / "shared" / "real-robots"
DRAKE = "iiwa14_drake.urdf"
ROBOTS = ["planar7", "cart9", "dlr7", "pa10", "iiwa14", DRAKE]
SRS = ["dlr7", "pa10", "iiwa14", DRAKE]

INVALID = settings(max_examples=60, deadline=None, derandomize=False,
                   suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
# Solver-backed properties skip shrinking: a failure there would otherwise cost minutes of
# re-solves; their assertion messages print the whole input (target, rotation, q_prev).
VALID = settings(max_examples=40, deadline=None,
                 phases=[Phase.explicit, Phase.reuse, Phase.generate, Phase.target],
                 suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])

COUNTS: Counter = Counter()
_ROBOTS: dict = {}
_SOLVERS: dict = {}


class FuzzCaseCount(UserWarning):
    """Carries the number of fuzz cases tried (shown in pytest's warnings summary)."""


def _robot(name: str) -> cp.Robot:
    if name not in _ROBOTS:
        if name == DRAKE:
            path = REAL / DRAKE
            if not path.is_file():
                pytest.skip(f"third-party robots folder {REAL} is absent")
            _ROBOTS[name] = cp.load_robot(path)
        else:
            _ROBOTS[name] = cp.load_robot(name)
    return _ROBOTS[name]


def _solver(name: str) -> cp.IKSolver:
    if name not in _SOLVERS:
        _SOLVERS[name] = cp.IKSolver(_robot(name))
    return _SOLVERS[name]


def _run(key: str, inner) -> None:
    """Run a hypothesis property, then report how many cases it tried."""
    before = COUNTS[key]
    t0 = time.perf_counter()
    try:
        inner()
    finally:  # reported also when the property fails (shrinking included)
        n = COUNTS[key] - before
        msg = f"fuzz: {key}: {n} cases in {time.perf_counter() - t0:.1f} s"
        print(msg)
        warnings.warn(msg, FuzzCaseCount, stacklevel=2)


def expect_error(fn, *names: str):
    """``fn()`` must raise a CatenaryError whose message contains one of ``names``."""
    try:
        out = fn()
    except cp.CatenaryError as e:
        msg = str(e).lower()
        assert any(n.lower() in msg for n in names), (
            f"{type(e).__name__} message does not name {names}: {e}")
        return e
    except BaseException as e:  # noqa: B036 - any other type escaping is the failure we look for
        raise AssertionError(f"{type(e).__name__} escaped instead of a CatenaryError: {e}\n"
                             + "".join(traceback.format_exception(e))) from None
    raise AssertionError(f"no error raised; returned {out!r:.200}")


# --- strategies ---------------------------------------------------------------------------------
finite = st.floats(-10.0, 10.0, allow_nan=False, allow_infinity=False)
nonfinite = st.sampled_from([math.nan, math.inf, -math.inf])
junk = st.one_of(
    st.none(), st.text(max_size=5), st.binary(max_size=3), st.just(object()), st.just({}),
    st.just({"x": 1.0}), st.just(1j), st.just([1j, 2.0, 3.0]), st.just({1.0, 2.0, 3.0}),
    st.just([[1.0], [2.0, 3.0]]), st.just([None, None, None]), st.just(["a", "b", "c"]),
)


def vectors(dim: int, bad_lengths=None):
    """Vectors that are not ``dim`` finite numbers (several bad kinds)."""
    lengths = bad_lengths or [n for n in range(7) if n != dim]
    with_nonfinite = st.tuples(st.lists(finite, min_size=dim, max_size=dim),
                               st.integers(0, dim - 1), nonfinite).map(
        lambda t: [*t[0][: t[1]], t[2], *t[0][t[1] + 1:]])
    wrong_len = st.sampled_from(lengths).flatmap(
        lambda n: st.lists(finite, min_size=n, max_size=n))
    nested = st.lists(finite, min_size=dim, max_size=dim).map(lambda v: [v])
    column = st.lists(finite, min_size=dim, max_size=dim).map(
        lambda v: np.array(v).reshape(-1, 1))
    scalar = finite
    return st.one_of(with_nonfinite, wrong_len, nested, column, scalar, junk)


def _given(v) -> bool:
    """None means "not given" for optional arguments: not a bad value there."""
    return v is not None


unit_quaternion = st.lists(st.floats(-1, 1), min_size=4, max_size=4).filter(
    lambda v: np.linalg.norm(v) > 0.1).map(lambda v: np.array(v) / np.linalg.norm(v))


def quat_to_rot(q) -> np.ndarray:
    w, x, y, z = q
    return pin.Quaternion(w, x, y, z).toRotationMatrix()


rotations = unit_quaternion.map(quat_to_rot)


def _bad_rotations():
    random_matrix = st.lists(finite, min_size=9, max_size=9).map(
        lambda v: np.array(v).reshape(3, 3)).filter(
        lambda m: np.abs(m.T @ m - np.eye(3)).max() > 1e-3)
    reflection = st.tuples(rotations, st.integers(0, 2)).map(
        lambda t: t[0] @ np.diag([-1.0 if i == t[1] else 1.0 for i in range(3)]))
    minus = rotations.map(lambda R: -R)
    scale = st.one_of(st.floats(0.0, 0.999), st.floats(1.001, 5.0), st.floats(-5.0, -0.001))
    scaled = st.tuples(rotations, scale).map(lambda t: t[1] * t[0])
    shapes = st.sampled_from([(2, 2), (3, 4), (4, 4), (9,), (1, 3, 3), (3,)])
    wrong_shape = st.tuples(rotations, shapes).map(
        lambda t: np.resize(t[0], t[1]))
    with_nan = st.tuples(rotations, st.integers(0, 8), nonfinite).map(
        lambda t: np.where(np.arange(9).reshape(3, 3) == t[1], t[2], t[0]))
    return st.one_of(random_matrix, reflection, minus, scaled, wrong_shape, with_nan,
                     junk.filter(lambda v: v is not None))


bad_rotations = _bad_rotations()


def _ref_position(r: cp.Robot) -> list[float]:
    """A valid target: the end-effector at the neutral configuration."""
    return r.ee_pose(r.neutral()).translation.tolist()


# --- 1. invalid inputs: IKSolver.solve ------------------------------------------------------------
@pytest.mark.parametrize("name", ROBOTS)
def test_bad_position(name):
    solver = _solver(name)
    dim = 2 if solver.kind == "planar" else 3
    bad_len = [n for n in range(7) if n not in (2, 3)] if dim == 2 else None

    @INVALID
    @given(vectors(3, bad_len) if dim == 3 else vectors(3, bad_len).filter(
        lambda v: np.asarray(v, dtype=object).shape != (2,)))
    def inner(position):
        COUNTS[f"bad position [{name}]"] += 1
        expect_error(lambda: solver.solve(position), "position")
        expect_error(lambda: cp.solve_ik(solver.robot, position), "position")

    _run(f"bad position [{name}]", inner)


@pytest.mark.parametrize("name", ROBOTS)
def test_bad_rotation(name):
    solver = _solver(name)
    r = solver.robot
    p = _ref_position(r)

    @INVALID
    # Valid rotations are targets for S-R-S arms and (Remark 4) planar chains, not for the cart.
    @given(st.one_of(bad_rotations, rotations) if r.kind == "cart" else bad_rotations)
    def inner(rotation):
        COUNTS[f"bad rotation [{name}]"] += 1
        expect_error(lambda: solver.solve(p, rotation), "rotation")

    _run(f"bad rotation [{name}]", inner)


@pytest.mark.parametrize("name", ROBOTS)
def test_bad_q_prev_and_field(name):
    solver = _solver(name)
    r = solver.robot
    p = _ref_position(r)
    fdim = 2 if r.kind == "planar" else 3

    @INVALID
    @given(vectors(r.nq).filter(_given), vectors(fdim).filter(_given), st.booleans())
    def inner(q_prev, field, which):
        COUNTS[f"bad q_prev/field [{name}]"] += 1
        if which:
            expect_error(lambda: solver.solve(p, q_prev=q_prev), "q_prev")
            expect_error(lambda: cp.solve_ik(r, p, q_prev=q_prev), "q_prev")
        else:
            expect_error(lambda: solver.solve(p, field=field), "field")

    _run(f"bad q_prev/field [{name}]", inner)


def _bad_halfspace_lists():
    normal_bad = vectors(3, [0, 1, 4, 5]).filter(
        lambda v: np.asarray(v, dtype=object).shape not in ((2,),))
    zero_normal = st.sampled_from([[0.0, 0.0, 0.0], [0.0, 0.0], [1e-300, 0.0, 0.0]])
    bad_pair = st.one_of(
        st.tuples(normal_bad, finite),
        st.tuples(zero_normal, finite),
        st.tuples(st.lists(finite, min_size=3, max_size=3), st.one_of(nonfinite, junk)),
        st.just(5), st.just(1.5), st.just((1.0, 2.0, 3.0)), st.just(([0.0, 0.0, 1.0],)),
    )
    lists = st.lists(bad_pair, min_size=1, max_size=3).flatmap(
        lambda bad: st.lists(st.tuples(st.just([0.0, 0.0, 1.0]), st.just(10.0)), max_size=2)
        .map(lambda good: good + bad))
    not_iterable = st.sampled_from([5, 2.5, True, object()]) | st.builds(
        co.HalfSpace, st.just([0.0, 0.0, 1.0]), st.just(1.0))
    return st.one_of(lists, not_iterable)


bad_halfspaces = _bad_halfspace_lists()


@pytest.mark.parametrize("name", ROBOTS)
def test_bad_halfspaces(name):
    solver = _solver(name)
    r = solver.robot
    p = _ref_position(r)

    @INVALID
    @given(bad_halfspaces, st.booleans())
    def inner(hs, as_option):
        COUNTS[f"bad halfspaces [{name}]"] += 1
        if as_option:
            expect_error(lambda: cp.IKSolver(r, halfspaces=hs), "halfspace")
        else:
            expect_error(lambda: solver.solve(p, halfspaces=hs), "halfspace")

    _run(f"bad halfspaces [{name}]", inner)


@pytest.mark.parametrize("name", ["planar7", "pa10"])
def test_bad_local(name):
    """``local`` must be LocalConstraints of the robot's node count and dimension."""
    solver = _solver(name)
    r = solver.robot
    p = _ref_position(r)
    nodes = r.nodes(r.neutral())
    dim = 2 if r.kind == "planar" else 3
    wrong = co.local_constraints(np.zeros((2, 5 - dim)), 0.0, [], math.inf)

    @INVALID
    @given(st.one_of(junk.filter(_given), st.just(5), st.just(nodes), st.just(wrong)))
    def inner(local):
        COUNTS[f"bad local [{name}]"] += 1
        expect_error(lambda: solver.solve(p, local=local), "local")

    _run(f"bad local [{name}]", inner)


# --- 1. invalid inputs: options -------------------------------------------------------------------
POSITIVE = ["alpha", "beta_step", "soft_weight", "horizontal_weight", "eps",
            "position_tolerance", "orientation_tolerance"]
NON_NEGATIVE = ["beta_max", "centring"]
bad_number = st.one_of(nonfinite, st.floats(-1e6, -1e-9), junk.filter(lambda v: v is not None))
bad_positive = st.one_of(bad_number, st.just(0.0), st.just(0), st.just(-0.0))
known_options = set(cp.IKOptions.__dataclass_fields__)


def _bad_option():
    positive = st.tuples(st.sampled_from(POSITIVE), bad_positive)
    non_negative = st.tuples(st.sampled_from(NON_NEGATIVE), bad_number)
    backend = st.tuples(st.just("backend"), st.one_of(
        st.text(max_size=8).filter(lambda s: s not in ("clarabel", "scs")), st.just(None),
        st.just(3), st.just("CLARABEL")))
    choice = st.tuples(st.sampled_from(["target_mode", "horizontal"]),
                       st.one_of(st.text(max_size=8).filter(
                           lambda s: s not in ("equal", "soft", "forward", "none", "backward")),
                           st.just(None), st.just(1)))
    angle = st.tuples(st.sampled_from(["theta", "vertical"]),
                      st.one_of(nonfinite, junk.filter(lambda v: v is not None)))
    flags = st.tuples(st.sampled_from(["joint_limits", "refine"]),
                      st.one_of(st.just("no"), st.just("false"), st.just(2.5), st.just([]),
                                st.just(None)))
    unknown = st.tuples(
        st.from_regex(r"\A[a-z_][a-z0-9_]{0,12}\Z").filter(lambda s: s not in known_options),
        st.one_of(finite, junk))
    return st.one_of(positive, non_negative, backend, choice, angle, flags, unknown)


bad_options = _bad_option()


@pytest.mark.parametrize("name", ROBOTS)
def test_bad_options(name):
    r = _robot(name)
    p = _ref_position(r)

    @INVALID
    @given(bad_options)
    def inner(option):
        COUNTS[f"bad options [{name}]"] += 1
        key, value = option
        expect_error(lambda: cp.IKSolver(r, **{key: value}), key)
        expect_error(lambda: cp.solve_ik(r, p, **{key: value}), key)

    _run(f"bad options [{name}]", inner)


def test_bad_robot_argument():
    @INVALID
    @given(st.one_of(junk, st.just(_robot("pa10").model), st.just("pa10")))
    def inner(robot):
        COUNTS["bad robot argument"] += 1
        expect_error(lambda: cp.IKSolver(robot), "robot")
        expect_error(lambda: cp.solve_ik(robot, [0.3, 0.0, 0.5]), "robot")

    _run("bad robot argument", inner)


# --- 1. invalid inputs: load_robot ---------------------------------------------------------------
def test_bad_robot_names():
    erd = example_robot_data_dir()
    known = set(cp.BUNDLED) | set(_ERD_ALIASES) | (
        {p.stem for p in erd.glob("*/*/*.urdf")} if erd is not None else set())
    names = st.one_of(
        st.text(min_size=0, max_size=12).filter(lambda s: s not in known),  # "a1" is a robot
        st.from_regex(r"\A[a-z]{1,8}\.urdf\Z"), st.from_regex(r"\A/no/such/dir/[a-z]{1,8}\Z"),
    )

    @INVALID
    @given(names)
    def inner(name):
        COUNTS["bad robot names"] += 1
        expect_error(lambda: cp.load_robot(name), "robot", "urdf", "name")

    _run("bad robot names", inner)


def test_bad_robot_types():
    @INVALID
    @given(st.one_of(st.none(), st.integers(), st.binary(max_size=4), st.just(["pa10"]),
                     st.just(object())))
    def inner(name):
        COUNTS["bad robot types"] += 1
        expect_error(lambda: cp.load_robot(name), "name_or_path")

    _run("bad robot types", inner)


def test_bad_load_arguments():
    frames = {f.name for f in _robot("pa10").model.frames}
    bad_tol = st.tuples(st.just("tolerance"), bad_positive)
    bad_frame = st.tuples(st.just("ee_frame"), st.one_of(
        st.text(max_size=8).filter(lambda s: s not in frames),
        st.integers(), st.just(["a"])))
    bad_tip = st.tuples(st.just("tip_offset"), vectors(3).filter(_given))

    @INVALID
    @given(st.one_of(bad_tol, bad_frame, bad_tip))
    def inner(arg):
        COUNTS["bad load_robot arguments"] += 1
        key, value = arg
        expect_error(lambda: cp.load_robot("pa10", **{key: value}), key)

    _run("bad load_robot arguments", inner)


_URDF_HEAD = '<?xml version="1.0"?>\n<robot name="fuzz">\n'


def _link(name):
    return (f'<link name="{name}"><inertial><mass value="1"/><origin xyz="0 0 0.1"/>'
            '<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>\n')


def _joint(i, kind, xyz, axis):
    lim = '<limit lower="-1" upper="1" effort="1" velocity="1"/>' if kind != "floating" else ""
    return (f'<joint name="j{i}" type="{kind}"><parent link="l{i}"/><child link="l{i + 1}"/>'
            f'<origin xyz="{xyz[0]} {xyz[1]} {xyz[2]}"/>'
            f'<axis xyz="{axis[0]} {axis[1]} {axis[2]}"/>{lim}</joint>\n')


def _chain_urdf(kinds, xyzs, axes):
    body = "".join(_link(f"l{i}") for i in range(len(kinds) + 1))
    body += "".join(_joint(i, k, x, a) for i, (k, x, a) in enumerate(zip(kinds, xyzs, axes,
                                                                          strict=True)))
    return _URDF_HEAD + body + "</robot>\n"


def _malformed_urdfs():
    garbage = st.text(max_size=200)
    truncated = st.integers(1, 200).map(
        lambda n: _chain_urdf(["revolute"] * 2, [(0, 0, 1)] * 2, [(0, 0, 1)] * 2)[:n])
    no_joint = st.just(_URDF_HEAD + _link("l0") + "</robot>\n")
    fixed_only = st.just(_chain_urdf(["fixed"], [(0, 0, 1)], [(0, 0, 1)]))
    floating = st.just(_chain_urdf(["floating", "revolute"], [(0, 0, 1)] * 2, [(0, 0, 1)] * 2))
    not_robot = st.just('<?xml version="1.0"?>\n<html><body/></html>\n')
    return st.one_of(garbage, truncated, no_joint, fixed_only, floating, not_robot)


def test_malformed_urdf(tmp_path_factory):
    folder = tmp_path_factory.mktemp("urdf")
    counter = iter(range(10**6))

    @INVALID
    @given(_malformed_urdfs())
    def inner(text):
        COUNTS["malformed URDF"] += 1
        path = folder / f"bad{next(counter)}.urdf"
        path.write_text(text)
        expect_error(lambda: cp.load_robot(path), "urdf", str(path.name), "joint")

    _run("malformed URDF", inner)
    expect_error(lambda: cp.load_robot(folder / "missing.urdf"), "urdf", "missing")
    expect_error(lambda: cp.load_robot(str(folder)), "urdf", "robot")


def test_unsupported_structures(tmp_path_factory):
    """Random 3-joint revolute chains with skew axes: no planar, cart or S-R-S structure."""
    folder = tmp_path_factory.mktemp("skew")
    counter = iter(range(10**6))
    offset = st.tuples(st.floats(0.2, 1.0), st.floats(0.2, 1.0), st.floats(0.2, 1.0))
    axis = unit_quaternion.map(lambda q: tuple(q[1:] / max(np.linalg.norm(q[1:]), 1e-3)))
    axis = axis.filter(lambda a: np.linalg.norm(a) > 0.5)

    @INVALID
    @given(st.lists(offset, min_size=3, max_size=3), st.lists(axis, min_size=3, max_size=3))
    def inner(xyzs, axes):
        ax = np.array(axes)
        if min(abs(np.linalg.det(ax)), np.linalg.norm(np.cross(ax[0], ax[1]))) < 0.05:
            return  # too close to parallel axes: might be a genuine planar chain
        COUNTS["unsupported structures"] += 1
        path = folder / f"skew{next(counter)}.urdf"
        path.write_text(_chain_urdf(["revolute"] * 3, xyzs, axes))
        e = expect_error(lambda: cp.load_robot(path), "joint", "axis", "axes", "structure")
        assert isinstance(e, (cp.UnsupportedStructureError, cp.URDFError)), type(e)

    _run("unsupported structures", inner)


# --- 1. invalid inputs: collision -----------------------------------------------------------------
bad_positive_scalar = st.one_of(bad_positive, st.just(True), st.just([1.0, 2.0]))


def _bad_obstacle():
    v3 = st.lists(finite, min_size=3, max_size=3)
    pos3 = st.lists(st.floats(0.1, 2.0), min_size=3, max_size=3)
    box = st.one_of(
        st.tuples(st.just("center"), st.builds(lambda c: (co.Box, (c, [1, 1, 1])), vectors(3))),
        st.tuples(st.just("half_extents"),
                  st.builds(lambda h: (co.Box, ([0, 0, 0], h)), st.one_of(
                      vectors(3), st.lists(st.floats(-2.0, 0.0), min_size=3, max_size=3)))),
        st.tuples(st.just("rotation"),
                  st.builds(lambda c, h, R: (co.Box, (c, h, R)), v3, pos3, bad_rotations)),
    )
    sphere = st.one_of(
        st.tuples(st.just("center"), st.builds(lambda c: (co.Sphere, (c, 1.0)), vectors(3))),
        st.tuples(st.just("radius"),
                  st.builds(lambda r: (co.Sphere, ([0, 0, 0], r)), bad_positive_scalar)),
    )
    capsule = st.one_of(
        st.tuples(st.just("radius"),
                  st.builds(lambda r: (co.Capsule, ([0, 0, 0], r, 1.0)), bad_positive_scalar)),
        st.tuples(st.just("half_length"),
                  st.builds(lambda h: (co.Capsule, ([0, 0, 0], 1.0, h)), bad_positive_scalar)),
        st.tuples(st.just("rotation"),
                  st.builds(lambda R: (co.Capsule, ([0, 0, 0], 1.0, 1.0, R)), bad_rotations)),
    )
    few = st.integers(0, 3).flatmap(lambda k: st.lists(v3, min_size=k, max_size=k))
    flat = st.tuples(st.lists(st.tuples(finite, finite), min_size=4, max_size=8), finite).map(
        lambda t: [[x, y, t[1]] for x, y in t[0]])
    collinear = st.lists(finite, min_size=4, max_size=8).map(lambda ts: [[t, 2 * t, 3] for t in ts])
    nan_mesh = st.tuples(st.integers(0, 11), nonfinite).map(
        lambda t: np.where(np.arange(12).reshape(4, 3) == t[0], t[1],
                           np.vstack([np.eye(3), np.zeros(3)])))
    mesh = st.tuples(st.just("vertices"), st.builds(
        lambda v: (co.ConvexMesh, (v,)),
        st.one_of(few, flat, collinear, nan_mesh, junk, st.just(np.zeros((5, 2))))))
    half = st.one_of(
        st.tuples(st.just("normal"), st.builds(
            lambda n: (co.HalfSpace, (n, 0.0)),
            st.one_of(vectors(3, [0, 1, 4]).filter(
                lambda v: np.asarray(v, dtype=object).shape != (2,)),
                st.just([0.0, 0.0, 0.0]), st.just([0.0, 0.0])))),
        st.tuples(st.just("offset"), st.builds(
            lambda o: (co.HalfSpace, ([0, 0, 1], o)),
            st.one_of(nonfinite, st.just(True), junk.filter(lambda v: v is not None)))),
    )
    return st.one_of(box, sphere, capsule, mesh, half)


def test_bad_obstacles():
    @INVALID
    @given(_bad_obstacle())
    def inner(case):
        COUNTS["bad obstacles"] += 1
        arg, (cls, args) = case
        expect_error(lambda: cls(*args), arg)

    _run("bad obstacles", inner)


def _one_point(nodes) -> bool:
    try:
        a = np.asarray(nodes, dtype=float)
    except (TypeError, ValueError):
        return False
    return a.shape in ((1, 2), (1, 3)) and bool(np.all(np.isfinite(a)))


def test_bad_local_constraints_and_min_distance():
    good_nodes = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]])
    sphere = co.Sphere([0.0, 5.0, 0.0], 1.0)
    nodes = st.one_of(vectors(3), st.just(np.zeros((0, 3))), st.just(np.zeros((3, 4))),
                      st.just(np.zeros((3, 1))))
    cases = st.one_of(
        st.tuples(st.just("nodes"), nodes.map(lambda n: {"nodes": n})),
        st.tuples(st.just("link_radius"), st.one_of(
            bad_number, st.just(True), st.just([0.1]), st.just([[0.1, 0.1]]),
            st.just([0.1, -0.1])).map(lambda r: {"link_radius": r})),
        st.tuples(st.just("obstacles"), st.one_of(
            st.just(sphere), st.just(5), st.just([1, 2]), st.just(["sphere"]), st.just(None),
            st.just([good_nodes])).map(lambda o: {"obstacles": o})),
        st.tuples(st.just("activation_distance"), st.one_of(
            st.just(math.nan), st.floats(-10, 0), st.just(True), junk.filter(
                lambda v: v is not None)).map(lambda a: {"activation_distance": a})),
        st.tuples(st.just("mode"), st.one_of(st.text(max_size=6).filter(
            lambda s: s not in ("planes", "balls")), st.just(None)).map(lambda m: {"mode": m})),
        st.tuples(st.just("fixed"), st.one_of(
            st.just(5), st.just([1.5]), st.just([7]), st.just([-9]), st.just([True]),
            st.just(["0"])).map(lambda f: {"fixed": f})),
        st.tuples(st.just("margin"), st.one_of(
            st.just(1.0), st.floats(-5, -1e-9), st.floats(1.0, 5.0), nonfinite, st.just(True),
            junk.filter(lambda v: v is not None)).map(lambda m: {"margin": m})),
    )

    @INVALID
    @given(cases)
    def inner(case):
        COUNTS["bad local_constraints/min_distance"] += 1
        arg, kw = case
        full = {"nodes": good_nodes, "link_radius": 0.1, "obstacles": [sphere],
                "activation_distance": 1.0, **kw}
        expect_error(lambda: co.local_constraints(**full), arg)
        if arg in ("nodes", "link_radius", "obstacles") and not _one_point(full["nodes"]):
            # (one point is no chain for local_constraints, but min_distance is inf there)
            expect_error(lambda: co.min_distance(full["nodes"], full["link_radius"],
                                                 full["obstacles"]), arg)

    _run("bad local_constraints/min_distance", inner)


# --- 1. invalid inputs: delta ---------------------------------------------------------------------
GEOM_FIELDS = ["base_radius", "platform_radius", "upper_arm", "lower_arm"]


def test_bad_delta():
    good = {"base_radius": 0.2, "platform_radius": 0.05, "upper_arm": 0.3, "lower_arm": 0.8}
    geometry = st.tuples(st.sampled_from(GEOM_FIELDS),
                         st.one_of(bad_positive, st.just(True), st.just("0.3")))
    angles = st.tuples(st.just("angles"), vectors(3))
    geom_arg = st.tuples(st.just("geometry"), st.one_of(junk, st.just(good), st.just(
        tuple(good.values()))))
    eps = st.tuples(st.just("eps"), bad_positive)

    @INVALID
    @given(st.one_of(geometry, angles, geom_arg, eps), st.integers(0, 2))
    def inner(case, which):
        COUNTS["bad delta"] += 1
        arg, value = case
        if arg in GEOM_FIELDS:
            expect_error(lambda: dl.DeltaGeometry(**{**good, arg: value}), arg)
        elif arg == "angles":
            fn = [dl.delta_forward, lambda a: dl.analytic_forward(dl.DEFAULT_DELTA, a),
                  lambda a: dl.DeltaForwardProblem().solve(a)][which]
            expect_error(lambda: fn(value), "angles")
        elif arg == "geometry":
            fn = [lambda g: dl.delta_forward([0.1, 0.1, 0.1], g),
                  lambda g: dl.analytic_forward(g, [0.1, 0.1, 0.1]),
                  dl.DeltaForwardProblem][which]
            expect_error(lambda: fn(value), "geometry")
        else:
            expect_error(lambda: dl.DeltaForwardProblem(eps=value), "eps")

    _run("bad delta", inner)


# --- 1. invalid inputs: scenarios -----------------------------------------------------------------
def test_bad_scenarios():
    cases = st.one_of(
        st.tuples(st.just("scenario"), st.text(max_size=8).filter(
            lambda s: s not in ("ellipse", "cart", "delta", "planar")).map(lambda s: (s, {}))),
        st.tuples(st.just("samples"), st.one_of(st.integers(-5, 2), st.just(3.5), st.just("10"),
                                                 st.just(True)).map(
            lambda v: ("ellipse", {"samples": v}))),
        st.tuples(st.just("scale"), bad_positive.map(lambda v: ("ellipse", {"scale": v}))),
        st.tuples(st.just("distance"), bad_number.map(lambda v: ("ellipse", {"distance": v}))),
        st.tuples(st.just("robot"), st.sampled_from(["planar7", "cart9"]).map(
            lambda v: ("ellipse", {"robot": v}))),
        st.tuples(st.just("robot"), st.sampled_from(["pa10", "planar7"]).map(
            lambda v: ("cart", {"robot": v}))),
        st.tuples(st.just("robot"), st.just(("ellipse", {"robot": "no_such_robot_xyz"}))),
        st.tuples(st.sampled_from(["horizontal", "concavity", "mode"]),
                  st.text(max_size=5)).map(lambda t: (t[0], ("cart", {t[0]: t[1]}))),
        st.tuples(st.just("steps"), st.one_of(st.integers(-3, 0), st.just(2.0)).map(
            lambda v: ("cart", {"steps": v}))),
        st.tuples(st.sampled_from(["start", "target"]), vectors(3)).map(
            lambda t: (t[0], ("cart", {t[0]: t[1]}))),
        st.tuples(st.just("n"), st.one_of(st.integers(-3, 0), st.just(1.5)).map(
            lambda v: ("delta", {"n": v}))),
        st.tuples(st.just("high"), st.just(("delta", {"low": 0.5, "high": 0.1}))),
        st.tuples(st.just("tolerance"), bad_positive.map(lambda v: ("delta",
                                                                    {"tolerance": v}))),
        st.tuples(st.from_regex(r"\A[a-z]{3,8}\Z").filter(
            lambda s: s not in ("robot", "samples", "scale", "distance", "tolerance", "progress")),
            st.just(1)).map(lambda t: (t[0], ("ellipse", {t[0]: t[1]}))),
    )

    @INVALID
    @given(cases)
    def inner(case):
        COUNTS["bad scenarios"] += 1
        arg, (name, kw) = case
        if arg in ("horizontal", "concavity", "mode") and kw[arg] in (
                "forward", "none", "backward", "up", "down", "step", "fast"):
            return
        names = (arg, "s-r-s", "cart", "robot") if arg == "robot" else (arg,)
        expect_error(lambda: run_scenario(name, **kw), *names)

    _run("bad scenarios", inner)


# --- 2. valid random inputs -----------------------------------------------------------------------
def _track_segment(r: cp.Robot):
    """World positions of the first node at both ends of the track (cart), or at neutral."""
    q0 = r.neutral()
    if r.kind != "cart":
        p = r.nodes(q0)[0]
        return p, p
    lo, hi = r.chain_limits()
    a = r.chain_angles(q0)
    ends = []
    for v in (lo[0], hi[0]):
        a2 = a.copy()
        a2[0] = v
        ends.append(r.nodes(r.configuration(a2))[0])
    return ends[0], ends[1]


def _segment_distance(p, a, b) -> float:
    d = b - a
    t = 0.0 if d @ d == 0 else float(np.clip((p - a) @ d / (d @ d), 0.0, 1.0))
    return float(np.linalg.norm(p - (a + t * d)))


def _directions(r: cp.Robot):
    raw = st.lists(st.floats(-1, 1), min_size=3, max_size=3).filter(
        lambda v: np.linalg.norm(v) > 0.1).map(lambda v: np.array(v) / np.linalg.norm(v))
    if r.kind != "planar":
        return raw
    pl = r.structure.plane
    return st.floats(-math.pi, math.pi).map(lambda t: math.cos(t) * pl.ex + math.sin(t) * pl.ey)


def check_result(r: cp.Robot, res, position, rotation, beyond: bool, label: str):
    """The rules for a result of a valid solve."""
    assert isinstance(res, cp.IKResult), label
    assert res.q.shape == (r.nq,), f"{label}: q shape {res.q.shape}"
    assert np.all(np.isfinite(res.q)), f"{label}: q not finite {res.q}"
    assert res.status in STATUSES, f"{label}: unknown status {res.status!r}"
    if res.success:
        assert res.status == "success", label
        assert not beyond, f"{label}: success beyond the reach"
        M = r.ee_pose(res.q)
        tol = 1e-6 * max(1.0, r.reach)
        err = float(np.linalg.norm(M.translation - position))
        assert err <= tol, f"{label}: success but FK position error {err:.3g} > {tol:.3g}"
        if rotation is not None:
            rerr = float(np.linalg.norm(pin.log3(M.rotation.T @ rotation)))
            assert rerr <= 1e-6, f"{label}: success but FK orientation error {rerr:.3g}"
        lo, hi = r.chain_limits()
        a = r.chain_angles(res.q)
        assert np.all(a >= lo - 1e-9) and np.all(a <= hi + 1e-9), (
            f"{label}: success outside the joint limits: {a} not in [{lo}, {hi}]")
    else:
        assert res.status != "success", label
        assert isinstance(res.message, str) and res.message.strip(), (
            f"{label}: failure {res.status!r} without a message")
        if beyond:
            assert res.status == "infeasible", (
                f"{label}: beyond the reach but status {res.status!r}: {res.message}")


def _valid_cases(r: cp.Robot):
    lo, hi = r.chain_limits()
    lo = np.where(np.isfinite(lo), lo, -math.pi)
    hi = np.where(np.isfinite(hi), hi, math.pi)
    angles = st.lists(st.floats(0.0, 1.0), min_size=len(lo), max_size=len(lo)).map(
        lambda u: lo + np.array(u) * (hi - lo))
    mode = st.sampled_from(["fk", "inside", "near", "beyond"])
    factor = {"inside": st.floats(0.0, 0.99), "near": st.floats(0.99, 1.01),
              "beyond": st.floats(1.002, 3.0), "fk": st.just(0.0)}
    srs = r.kind == "srs"
    rot_mode = st.sampled_from(["none", "fk", "random"] if srs else ["none"])
    return mode.flatmap(lambda m: st.tuples(
        st.just(m), angles, factor[m], _directions(r), rot_mode, rotations,
        st.one_of(st.none(), angles), st.booleans(),
        st.floats(0.0, 1.0)))


@pytest.mark.parametrize("name", ROBOTS)
def test_valid_targets(name):
    solver = _solver(name)
    r = solver.robot
    a_end, b_end = _track_segment(r)

    @VALID
    @given(_valid_cases(r))
    def inner(case):
        mode, angles, f, u, rot_mode, R_rand, prev, planar2d, along = case
        COUNTS[f"valid targets [{name}]"] += 1
        q = r.configuration(angles)
        M = r.ee_pose(q)
        if mode == "fk":
            position = M.translation.copy()
        else:
            position = a_end + along * (b_end - a_end) + f * r.reach * u
        rotation = {"none": None, "fk": M.rotation.copy(), "random": R_rand}[rot_mode]
        dist = _segment_distance(position, a_end, b_end)
        beyond = dist > r.reach * 1.001
        q_prev = None if prev is None else r.configuration(prev)
        target = position
        if r.kind == "planar" and planar2d:
            target = r.structure.plane.to_plane(position)
        label = (f"{name} mode={mode} position={position.tolist()} rotation="
                 f"{None if rotation is None else rotation.tolist()} q_prev="
                 f"{None if q_prev is None else q_prev.tolist()} dist/reach={dist / r.reach:.4f}")
        res = solver.solve(target, rotation, q_prev=q_prev)
        check_result(r, res, position, rotation, beyond, label)

    _run(f"valid targets [{name}]", inner)


@pytest.mark.parametrize("name", ["planar7", "cart9", "pa10"])
def test_valid_halfspaces(name):
    """Random workspace half-spaces (the base inside): a success keeps every node inside; a
    target outside one is never a success (it is outside the admissible workspace)."""
    solver = _solver(name)
    r = solver.robot
    base = r.nodes(r.neutral())[0]

    @VALID
    @given(_valid_cases(r).filter(lambda c: c[0] != "beyond"), _directions(r),
           st.floats(0.0, 1.0), st.booleans())
    def inner(case, n, off, cut_target):
        mode, angles, f, u, _, _, _, _, _ = case
        COUNTS[f"valid halfspaces [{name}]"] += 1
        q = r.configuration(angles)
        position = r.ee_pose(q).translation.copy() if mode == "fk" else base + f * r.reach * u
        along = float(n @ (position - base))
        if cut_target and abs(along) > 1e-3 * r.reach:
            # A plane between the base and the target: the target is outside the workspace.
            n = n if along > 0 else -n
            offset = float(n @ base + 0.9 * off * abs(along))
        else:
            offset = float(n @ base + off * r.reach)  # the fixed base node is inside
        hs = [co.HalfSpace(n, offset)]
        res = solver.solve(position, halfspaces=hs)
        label = f"{name} position={position.tolist()} halfspace=({n.tolist()}, {offset})"
        check_result(r, res, position, None, False, label)
        tol = 1e-6 * max(1.0, r.reach)
        if n @ position > offset + tol:
            assert not res.success, f"{label}: success with the target outside the half-space"
        if res.success:
            worst = float(np.max(r.nodes(res.q)[1:] @ n - offset))
            assert worst <= tol, f"{label}: success with a node {worst:.3g} outside"

    _run(f"valid halfspaces [{name}]", inner)


def test_valid_delta():
    @VALID
    @given(st.lists(st.floats(-0.3, 1.0), min_size=3, max_size=3))
    def inner(angles):
        COUNTS["valid delta"] += 1
        res = dl.delta_forward(angles)
        assert res.status in dl.STATUSES, res.status
        if res.success:
            ref = dl.analytic_forward(dl.DEFAULT_DELTA, angles)
            assert np.linalg.norm(res.platform_position - ref) <= 1e-5, (angles, res)
        else:
            assert res.message, (angles, res.status)

    _run("valid delta", inner)


# --- 3. counts ------------------------------------------------------------------------------------
# --- 4. completeness: a reachable target succeeds -------------------------------------------------
COMPLETE = settings(max_examples=120, deadline=None,
                    phases=[Phase.explicit, Phase.reuse, Phase.generate],
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])


@pytest.mark.parametrize("name", ROBOTS)
def test_reachable_targets_succeed(name):
    """FK of an in-limit configuration is reachable by construction: it must succeed (full pose
    for S-R-S arms, position for every robot), FK-confirmed inside the limits."""
    r = _robot(name)
    solver = _solver(name)
    lo, hi = r.chain_limits()
    lo = np.where(np.isfinite(lo), lo, -np.pi)
    hi = np.where(np.isfinite(hi), hi, np.pi)
    modes = [True, False] if name in SRS else [False]

    @COMPLETE
    @given(st.lists(st.floats(0.0, 1.0), min_size=len(lo), max_size=len(lo)),
           st.sampled_from(modes))
    def inner(u, full):
        COUNTS[f"reachable targets [{name}]"] += 1
        q = r.configuration(lo + (hi - lo) * np.asarray(u))
        M = r.ee_pose(q)
        rotation = M.rotation if full else None
        res = solver.solve(M.translation, rotation)
        label = f"{name} q={np.round(r.chain_angles(q), 6).tolist()} full={full}"
        assert res.success, f"{label}: reachable target not solved: {res.status}: {res.message}"
        check_result(r, res, M.translation, rotation, False, label)

    _run(f"reachable targets [{name}]", inner)


# --- 5. the near-orthonormal acceptance band ---------------------------------------------------
@pytest.mark.parametrize("name", SRS)
def test_near_orthonormal_band(name):
    """A rotation off SO(3) by up to 1e-7 is accepted (projected, then solved against the
    projection); one off by 1e-5 or more is refused, naming 'rotation'."""
    r = _robot(name)
    solver = _solver(name)

    @INVALID
    @given(st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4).filter(
        lambda q: np.linalg.norm(q) > 0.1), st.lists(st.floats(-1.0, 1.0), min_size=9,
                                                      max_size=9), st.floats(-7.5, -4.5))
    def inner(qv, noise, log_eps):
        COUNTS[f"near-orthonormal band [{name}]"] += 1
        R = quat_to_rot(np.asarray(qv))
        E = np.asarray(noise).reshape(3, 3)
        E = E / max(np.abs(E).max(), 1e-12) * 10.0**log_eps
        Rn = R + E
        dev = float(np.abs(Rn.T @ Rn - np.eye(3)).max())
        p = r.ee_pose(r.neutral()).translation
        if dev <= 1e-6:
            res = solver.solve(p, Rn)
            assert res.status in STATUSES
        else:
            expect_error(lambda: solver.solve(p, Rn), "rotation")

    _run(f"near-orthonormal band [{name}]", inner)


# --- 6. the command line's argument surface ----------------------------------------------------
CLI_CASES = [
    ["ellipse", "--samples", "2"], ["ellipse", "--samples", "abc"], ["ellipse", "--scale", "nan"],
    ["ellipse", "--robot", "no_such_robot"], ["ellipse", "--robot", "/no/such.urdf"],
    ["ellipse", "--poses", "1"], ["ellipse", "--out", "/no/such/dir/run.json"],
    ["cart", "--horizontal", "sideways"], ["cart", "--steps", "0"], ["cart", "--start", "1", "2"],
    ["cart", "--centring", "-1"], ["delta", "--n", "0"], ["delta", "--low", "inf"],
    ["planar", "--step", "-0.5"], ["planar", "--moves-file", "/no/such/file"],
    ["nosuch"], ["ellipse", "--interpolate", "0", "--samples", "6"], [],
]


@pytest.mark.parametrize("args", CLI_CASES, ids=lambda a: " ".join(a) or "(none)")
def test_cli_argument_surface(args, tmp_path):
    """Bad arguments: exit status 2, a short error on stderr, never a traceback."""
    import subprocess
    import sys

    COUNTS["cli arguments"] += 1
    proc = subprocess.run([sys.executable, "-m", "catenary_pin.track", *args, "--quiet"]
                          if args and args[0] != "nosuch" else
                          [sys.executable, "-m", "catenary_pin.track", *args],
                          capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert proc.returncode == 2, (args, proc.returncode, proc.stderr[-500:])
    assert "Traceback" not in proc.stderr, proc.stderr
    assert "error" in proc.stderr.lower()


# --- 7. SafeTracker inputs ---------------------------------------------------------------------
def test_safe_tracker_inputs():
    from catenary_pin.track.safe_tracker import SafeTracker

    r = _robot("pa10")
    tracker = SafeTracker(_solver("pa10"), [co.Box([0.45, 0.25, 0.5], [0.04, 0.04, 0.04])],
                          link_radius=0.03)
    q = r.configuration(np.array([0.0, 0.4, 0.0, 1.2, 0.0, 0.5, 0.0]))

    M = r.ee_pose(q)
    p_ok, R_ok = M.translation.copy(), M.rotation.copy()

    @INVALID
    @given(st.one_of(vectors(3, bad_lengths=[1, 2, 4]), st.just(p_ok)),
           st.one_of(st.just(R_ok), st.sampled_from(_bad_rotations_list())))
    def inner(goal, rotation):
        COUNTS["SafeTracker inputs"] += 1
        if goal is p_ok and rotation is R_ok:
            out = tracker.step(q, goal, rotation)  # the one valid combination
            assert out.status in (*STATUSES, "collision") and out.success
            return
        expect_error(lambda: tracker.step(q, goal, rotation), "position", "rotation")

    _run("SafeTracker inputs", inner)


def _bad_rotations_list():
    R = np.eye(3)
    return [2 * R, R @ np.diag([1.0, 1.0, -1.0]), np.full((3, 3), np.nan), np.ones((2, 2)),
            R + 1e-3, R + 1e-5j]


def test_zz_case_counts():
    """Runs last (file order): the per-property table and the total, as a warning and printed."""
    per_property: Counter = Counter()
    for k, v in COUNTS.items():
        per_property[k.split(" [")[0]] += v
    lines = [f"  {k}: {v}" for k, v in sorted(per_property.items())]
    msg = (f"fuzz: {sum(COUNTS.values())} cases in total over {len(COUNTS)} runs\n"
           + "\n".join(lines))
    print(msg)
    warnings.warn(msg, FuzzCaseCount, stacklevel=1)


@pytest.mark.parametrize("offset", ["7", " 1", "1e3", b"1", True])
def test_a_numeric_string_is_no_halfspace_offset(offset):
    """Found by the fuzz above in CI: ``float()`` reads "7" and b"1", so a half-space with such
    an offset was accepted and the solve reported the target outside the workspace."""
    r = _robot("pa10")
    with pytest.raises(cp.InvalidArgumentError, match="offset"):
        _solver("pa10").solve(_ref_position(r), halfspaces=[([0.0, 0.0, 1.0], offset)])
