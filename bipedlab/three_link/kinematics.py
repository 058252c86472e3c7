"""Direct and inverse kinematics of the three-link biped (report "Kinematics", eq. 15-17).

Conventions (docs/model.md): origin at the stance foot, x forward, z up; every angle is measured from the
vertical, positive from +z towards +x, with e(a) = (sin a, cos a):

* q1, stance leg, the foot->hip vector: hip p_h = l1 e(q1);
* q2, swing leg, the swing-foot->hip vector: swing foot p_swf = p_h - l2 e(q2);
* q3, torso, hip->tip: torso tip p_t = p_h + l3 e(q3).

The point masses sit at the link mid-points. Everything here is derived once with sympy and lambdified
(``cse=True``); the symbolic expressions are also what :mod:`bipedlab.three_link.dynamics` and :mod:`bipedlab.three_link.impact`
differentiate, so the kinematics and the dynamics cannot disagree.

Departure from the report: eq. 16 prints x_swf = l1 sin q1 + l2 sin q2, z_t = l1 cos q1 + l3 sin q3 and
several velocity rows without their q-dot factors; eq. 17 drops the d z_t / d q3 entry. The expressions
below are the derived ones (x_swf = l1 sin q1 - l2 sin q2, z_t = l1 cos q1 + l3 cos q3) and the tests check
every Jacobian against finite differences.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np
import sympy as sp

from bipedlab.lambdify_cache import cached_lambdify
from bipedlab.three_link import rules as three_link
from bipedlab.validation import as_rows, as_vector, real_number
from bipedlab.params import params_or_default
from bipedlab.params import BipedParams

POINT_NAMES = ("hip", "swing_foot", "torso_tip", "stance_mass", "swing_mass", "torso_mass")
TASK_COORDINATES = ("x_hip", "z_hip", "x_swing_foot", "z_swing_foot", "x_torso_tip", "z_torso_tip")


@cache
def symbols():
    """The sympy symbols (q, dq, params) shared by every derivation in the package."""
    q = sp.Matrix(sp.symbols("q1 q2 q3", real=True))
    dq = sp.Matrix(sp.symbols("dq1 dq2 dq3", real=True))
    m1, m2, m3, l1, l2, l3, g = sp.symbols("m1 m2 m3 l1 l2 l3 g", positive=True)
    return q, dq, (m1, m2, m3, l1, l2, l3, g)


def _e(angle):
    return sp.Matrix([sp.sin(angle), sp.cos(angle)])


@cache
def symbolic_points() -> dict[str, sp.Matrix]:
    """Positions of the hip, swing foot, torso tip and the three mass points (stance frame), as sympy."""
    q, _, (_, _, _, l1, l2, l3, _) = symbols()
    hip = l1 * _e(q[0])
    return {
        "hip": hip,
        "swing_foot": hip - l2 * _e(q[1]),
        "torso_tip": hip + l3 * _e(q[2]),
        "stance_mass": l1 / 2 * _e(q[0]),
        "swing_mass": hip - l2 / 2 * _e(q[1]),
        "torso_mass": hip + l3 / 2 * _e(q[2]),
    }


@cache
def symbolic_task_jacobian() -> sp.Matrix:
    """d(x_hip, z_hip, x_swf, z_swf, x_t, z_t)/dq, the (6, 3) task-space Jacobian of report eq. 17 (derived)."""
    q, _, _ = symbols()
    pts = symbolic_points()
    return sp.Matrix([*pts["hip"], *pts["swing_foot"], *pts["torso_tip"]]).jacobian(q)


@cache
def _numeric():
    # each expression is derived inside its build function: only when the on-disk cache has no entry
    def terms():
        q, dq, par = symbols()
        pts = symbolic_points()
        return q, dq, par, pts, [pts[name].jacobian(q) for name in POINT_NAMES]

    def positions():
        q, dq, par, pts, _ = terms()
        return (q, par), sp.Matrix.vstack(*[pts[name].T for name in POINT_NAMES])  # 6 x 2

    def velocities():
        q, dq, par, _, jacobians = terms()
        return (q, dq, par), sp.Matrix.vstack(*[(J * dq).T for J in jacobians])

    def jacobian(index):
        def build():
            q, dq, par, _, jacobians = terms()
            return (q, par), jacobians[index]
        return build

    def task_jacobian():
        q, dq, par = symbols()
        return (q, par), symbolic_task_jacobian()

    def function(name, build):
        return cached_lambdify(f"three_link_{name}", build, "numpy", derived_in=__file__)

    return {
        "positions": function("positions", positions),
        "velocities": function("velocities", velocities),
        "jacobians": {name: function(f"jacobian_{name}", jacobian(i)) for i, name in enumerate(POINT_NAMES)},
        "task_jacobian": function("task_jacobian", task_jacobian),
    }


@dataclass(frozen=True)
class BipedPoints:
    """Positions (or velocities) of the key points, each a (2,) array (x, z) in the stance-foot frame [m]."""

    hip: np.ndarray
    swing_foot: np.ndarray
    torso_tip: np.ndarray
    stance_mass: np.ndarray
    swing_mass: np.ndarray
    torso_mass: np.ndarray

    def as_array(self) -> np.ndarray:
        """(6, 2) array in the order of :data:`POINT_NAMES`."""
        return np.vstack([getattr(self, name) for name in POINT_NAMES])


def _as_points(array: np.ndarray) -> BipedPoints:
    array = np.asarray(array, dtype=float)
    return BipedPoints(**{name: array[i].copy() for i, name in enumerate(POINT_NAMES)})


def forward_kinematics(q, params: BipedParams | None = None) -> BipedPoints:
    """Positions of the hip, swing foot, torso tip and mass points for the configuration q [rad]."""
    p = params_or_default(params)
    q = as_vector(q, 3, "q")
    return _as_points(_numeric()["positions"](q, p.as_tuple()))


def positions_of_samples(q, params: BipedParams | None = None) -> np.ndarray:
    """The points of :func:`forward_kinematics` for many configurations at once: ``q`` of shape (n, 3) [rad]
    -> (n, 6, 2) [m], the points in the order of :data:`POINT_NAMES` (the same generated function, called
    once on the columns instead of once per configuration)."""
    p = params_or_default(params)
    q = as_rows(q, 3, "q")
    return np.moveaxis(np.asarray(_numeric()["positions"](q.T, p.as_tuple()), dtype=float).reshape(6, 2, -1), -1, 0)


def point_velocities(q, dq, params: BipedParams | None = None) -> BipedPoints:
    """Velocities [m/s] of the key points for the state (q, dq) [rad, rad/s]: J(q) dq for each point."""
    p = params_or_default(params)
    q = as_vector(q, 3, "q")
    dq = as_vector(dq, 3, "dq")
    return _as_points(_numeric()["velocities"](q, dq, p.as_tuple()))


def point_jacobian(point: str, q, params: BipedParams | None = None) -> np.ndarray:
    """The (2, 3) Jacobian d(x, z)/dq of one of :data:`POINT_NAMES` [m/rad]."""
    if point not in POINT_NAMES:
        raise ValueError(f"unknown point {point!r}; choose one of {POINT_NAMES}")
    p = params_or_default(params)
    q = as_vector(q, 3, "q")
    return np.asarray(_numeric()["jacobians"][point](q, p.as_tuple()), dtype=float)


def task_space_jacobian(q, params: BipedParams | None = None) -> np.ndarray:
    """The (6, 3) task-space Jacobian of report eq. 17, rows in the order of :data:`TASK_COORDINATES`.

    This is the derived Jacobian; the report's printed eq. 17 misses the l3 sin q3 term of d z_t / d q3 and
    has the sign of the swing-foot rows flipped relative to its own eq. 16.
    """
    p = params_or_default(params)
    q = as_vector(q, 3, "q")
    return np.asarray(_numeric()["task_jacobian"](q, p.as_tuple()), dtype=float)


def hip_velocity(q, dq, params: BipedParams | None = None):
    """Forward hip velocity x_hip_dot = l1 cos(q1) dq1 [m/s]; works on arrays of states (q[..., 0])."""
    p = params_or_default(params)
    q = np.asarray(q, dtype=float)
    dq = np.asarray(dq, dtype=float)
    return three_link.hip_velocity(q[..., 0], dq[..., 0], p.l1)


def swing_foot_height(q, params: BipedParams | None = None):
    """z_swf = l1 cos q1 - l2 cos q2 [m]; zero in double support (q2 = -q1) and at mid-swing (q2 = q1)."""
    p = params_or_default(params)
    q = np.asarray(q, dtype=float)
    return three_link.swing_foot_height(q[..., 0], q[..., 1], p.l1, p.l2)


def step_length(q, params: BipedParams | None = None):
    """x_swf = l1 sin q1 - l2 sin q2 [m]: how far ahead of the stance foot the swing foot is."""
    p = params_or_default(params)
    q = np.asarray(q, dtype=float)
    return three_link.step_length(q[..., 0], q[..., 1], p.l1, p.l2)


MAX_IK_TOL = 0.1
"""Largest relative tolerance :func:`inverse_kinematics` accepts (10 % of a link length)."""


class UnreachableError(ValueError):
    """An inverse-kinematics target that no configuration of the rigid, knee-less biped reaches."""


def inverse_kinematics(
    *,
    swing_foot=None,
    hip=None,
    torso_angle: float | None = None,
    torso_tip=None,
    params: BipedParams | None = None,
    tol: float = 1e-9,
) -> np.ndarray:
    """Configuration q = [q1, q2, q3] [rad] from key-point positions relative to the stance foot [m].

    The legs are rigid and knee-less, so the hip always lies on the circle |p_h| = l1 and the swing foot on
    the circle of radius l2 about the hip. Give:

    * ``hip`` and ``swing_foot``: q1 = atan2(x_h, z_h), q2 = atan2(x_h - x_f, z_h - z_f); both distances are
      checked against l1 and l2 (relative tolerance ``tol``).
    * ``swing_foot`` only: the hip is an intersection of the circles of radius l1 about the stance foot and
      l2 about the swing foot. **Branch choice**: of the two intersections we return the one with the hip
      on the upper side of the foot-to-foot line (the upright walker; the other is the biped hanging
      upside down). At |p_swf| = l1 + l2 the two coincide.
    * ``hip`` only: q1 from the hip; q2 = -q1 (double support) is *not* assumed: give the swing foot too.

    The torso comes from ``torso_angle`` (q3 directly) or ``torso_tip`` (q3 = atan2 of the hip->tip vector,
    whose length must be l3). A target no configuration reaches raises :class:`UnreachableError` (a
    ``ValueError``) saying which distance is off. ``tol`` must be in [0, 0.1].
    """
    p = params_or_default(params)
    tol = real_number(tol, "tol")
    if not 0.0 <= tol <= MAX_IK_TOL:
        # a NaN tol accepted any distance (a wrong pose), a negative one blamed a reachable target
        raise ValueError(f"tol must be in [0, {MAX_IK_TOL:g}] (relative tolerance on the link lengths), got {tol!r}")
    if swing_foot is None:
        raise ValueError("inverse_kinematics needs the swing_foot position (and optionally the hip)")
    foot = as_vector(swing_foot, 2, "swing_foot")

    def check_distance(vector, length, what):
        distance = float(np.hypot(*vector))
        if abs(distance - length) > tol * max(1.0, length):
            raise UnreachableError(f"{what} is {distance:.6g} m away but the link is {length:.6g} m long")

    if hip is not None:
        hip_xz = as_vector(hip, 2, "hip")
        check_distance(hip_xz, p.l1, "the hip (from the stance foot)")
    else:
        d = float(np.hypot(*foot))
        if d > p.l1 + p.l2 + tol or d < abs(p.l1 - p.l2) - tol:
            raise UnreachableError(
                f"the swing foot is {d:.6g} m from the stance foot; reachable distances are "
                f"[{abs(p.l1 - p.l2):.6g}, {p.l1 + p.l2:.6g}] m"
            )
        d = min(max(d, abs(p.l1 - p.l2)), p.l1 + p.l2)
        if d == 0.0:
            raise UnreachableError("the swing foot coincides with the stance foot: the hip is undetermined")
        along = (p.l1**2 - p.l2**2 + d**2) / (2 * d)
        across = np.sqrt(max(p.l1**2 - along**2, 0.0))
        unit = foot / d
        normal = np.array([-unit[1], unit[0]])  # left of the foot-to-foot line
        if normal[1] < 0 or (normal[1] == 0 and normal[0] < 0):
            normal = -normal
        hip_xz = along * unit + across * normal
    check_distance(hip_xz - foot, p.l2, "the swing foot (from the hip)")
    q1 = np.arctan2(hip_xz[0], hip_xz[1])
    q2 = np.arctan2(hip_xz[0] - foot[0], hip_xz[1] - foot[1])
    if (torso_angle is None) == (torso_tip is None):
        raise ValueError("give exactly one of torso_angle or torso_tip")
    if torso_tip is not None:
        tip = as_vector(torso_tip, 2, "torso_tip") - hip_xz
        check_distance(tip, p.l3, "the torso tip (from the hip)")
        q3 = np.arctan2(tip[0], tip[1])
    else:
        q3 = float(as_vector([torso_angle], 1, "torso_angle")[0])
    return np.array([q1, q2, q3])
