"""Elasto-geometric chain model: the geometric chain plus load-dependent deflections.

TALOS's hips bend under load (Villa et al., Humanoids 2022; Gepetto/flex-joints): two passive
rotations at each hip centre, ahead of the hip yaw joint, ``R = P1 Ry(d_y) Rx(d_x) Rz(q1)``
(``P1`` the yaw joint's placement). Each compliant axis deflects as ``d = c tau``: ``c`` its
compliance [rad/(N m)], an unknown beside the geometric parameters, and ``tau`` the static
moment about the axis of everything on the foot side of it: the wrench that the sole applies to
the leg (the ankle F/T sensor's, carried up the leg) plus the gravity of the leg links between
the sensor and the axis (from the URDF inertias). The leg is walked from the foot upward, so
the moment at an axis is taken about the axis as the deflections below it have turned it: the
deflection is exact at static equilibrium, not a linearisation.

A posture of this model is ``u = (q, f, m)``: the 15 chain joints [rad] in chain order, then the
ankle wrench, force [N] and moment [N m] about the sole origin, in the sole frame, applied *to
the leg* by the sole (the ground reaction; the opposite of what a sensor mounted "leg on sole"
reads). Logs without force data get that wrench from `planecal.calib.model.loads`.

Per-joint compliance along the leg joints' own axes is an option (``joint_compliance``): the
joint then turns by ``q + c tau``, ``tau`` the moment about its axis. Torso and arm joints are
not offered: their load comes down from the hand and the arm, not up from the ankle.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np
import pinocchio as pin

from planecal.calib.model.kinematics import ChainModel
from planecal.core.errors import PlanecalError
from planecal.models.lie import ca_rot_axis, ca_so3_exp
from planecal.models.tree import revolute_axis

WRENCH_SIZE = 6
"""Ankle wrench per posture: force [N] then moment [N m] (sole frame, about the sole origin)."""
HIP_FLEX_AXES = ("y", "x")
"""Passive hip rotations in kinematic order (pelvis side first), as in the scene and flex-joints."""
COMPLIANCE = "compliance"
"""Component name of a compliance parameter ``<axis>.compliance`` [rad/(N m)]."""
STANDARD_GRAVITY_M_S2 = 9.81
"""Gravity [m/s^2] of MuJoCo's and Pinocchio's defaults."""


@dataclass(frozen=True)
class CompliantAxis:
    """One compliant rotation of a leg.

    Attributes:
        name: parameter prefix, ``<side>_hip_flex_<x|y>`` or the URDF joint's name.
        joint: the leg joint it belongs to (the hip yaw joint a hip-flex rotation precedes).
        axis: 0, 1, 2 for x, y, z of the frame it turns in.
        hip_flex: True for a passive hip rotation, False for a joint's own axis.
    """

    name: str
    joint: str
    axis: int
    hip_flex: bool

    @property
    def parameter(self) -> str:
        """Its parameter name, ``<axis>.compliance`` [rad/(N m)]."""
        return f"{self.name}.{COMPLIANCE}"


def hip_flex_name(side: str, axis: str) -> str:
    """Parameter prefix of one passive hip rotation (the scene's joint name)."""
    return f"{side}_hip_flex_{axis}"


def compliant_axes(
    side: str,
    hip_flex: Sequence[str] = HIP_FLEX_AXES,
    joint_compliance: Sequence[str] = (),
    model: pin.Model | None = None,
) -> tuple[CompliantAxis, ...]:
    """The compliant axes of chain ``side``: hip-flex rotations (subset of "y", "x") and leg
    joints by URDF name, in kinematic order from the pelvis down."""
    from planecal.models import get_chain, load_pinocchio_model

    chain = get_chain(side)
    model = model if model is not None else load_pinocchio_model()
    bad = [a for a in hip_flex if a not in HIP_FLEX_AXES]
    if bad or len(set(hip_flex)) != len(tuple(hip_flex)):
        raise PlanecalError(f'hip-flex axes must be distinct among "y" and "x"; got {hip_flex!r}')
    bad = [j for j in joint_compliance if j not in chain.leg_joints]
    if bad:
        raise PlanecalError(
            f"per-joint compliance is for the leg joints of chain {side!r} "
            f"({', '.join(chain.leg_joints)}); got {', '.join(bad)}"
        )
    out = [
        CompliantAxis(hip_flex_name(side, a), chain.leg_joints[0], "xyz".index(a), True)
        for a in HIP_FLEX_AXES
        if a in hip_flex
    ]
    out += [
        CompliantAxis(j, j, revolute_axis(model, model.getJointId(j)), False)
        for j in chain.leg_joints
        if j in joint_compliance
    ]
    if not out:
        raise PlanecalError("an elastic model needs at least one compliant axis")
    return tuple(out)


def leg_link_masses(model: pin.Model, side: str) -> list[tuple[float, np.ndarray]]:
    """(mass [kg], centre of mass [m] in the link frame) of leg links 1..6 of ``side``, above
    the ankle sensor: link 6 without the sole link fixed below it (which sits on the sensor's
    ground side)."""
    from planecal.models import get_chain

    chain = get_chain(side)
    out = []
    for j in chain.leg_joints:
        jid = model.getJointId(j)
        inertia = model.inertias[jid]
        mass, com = float(inertia.mass), np.array(inertia.lever)
        for f in model.frames:
            if (
                f.parentJoint == jid
                and f.type == pin.FrameType.FIXED_JOINT
                and f.name == chain.foot_fixed_joint
            ):
                sole = f.placement.act(f.inertia)
                com = (mass * com - sole.mass * np.array(sole.lever)) / (mass - sole.mass)
                mass -= float(sole.mass)
        out.append((mass, com))
    return out


class ElasticChainModel(ChainModel):
    """`ChainModel` whose legs bend: postures ``u = (q, f, m)`` (21 values), parameters
    ``theta`` (108 geometric) then one compliance [rad/(N m)] per compliant axis.

    Args:
        side, plane_in_foot, contact_in_tool, model: as `ChainModel`.
        axes: the compliant axes (default: both hip-flex rotations of ``side``).
        gravity_in_foot: gravity [m/s^2] in the sole frame (default: a flat sole, -9.81 z).
    """

    def __init__(
        self,
        side: str,
        plane_in_foot: np.ndarray,
        contact_in_tool: np.ndarray,
        model: pin.Model | None = None,
        axes: Sequence[CompliantAxis] | None = None,
        gravity_in_foot: Sequence[float] = (0.0, 0.0, -STANDARD_GRAVITY_M_S2),
    ):
        from planecal.models import load_pinocchio_model

        model = model if model is not None else load_pinocchio_model()
        self.axes = tuple(axes) if axes is not None else compliant_axes(side, model=model)
        self.gravity_in_foot = np.asarray(gravity_in_foot, dtype=float)
        if self.gravity_in_foot.shape != (3,) or not np.all(np.isfinite(self.gravity_in_foot)):
            raise PlanecalError("gravity_in_foot must be 3 finite values [m/s^2]")
        super().__init__(side, plane_in_foot, contact_in_tool, model)
        self.geometric_names = self.parameter_names
        self.parameter_names = self.geometric_names + self.compliance_names

    @property
    def compliance_names(self) -> tuple[str, ...]:
        """Compliance parameter names, one per compliant axis (after the 108 geometric)."""
        return tuple(a.parameter for a in self.axes)

    @property
    def extra_parameter_names(self) -> tuple[str, ...]:
        """Parameters beyond the geometric ones: the compliances."""
        return self.compliance_names

    @property
    def nq(self) -> int:
        """Inputs per posture: the 15 joints then the 6 ankle-wrench components."""
        return len(self.joint_names) + WRENCH_SIZE

    @property
    def ntheta(self) -> int:
        """Parameters of the chain: 108 geometric then the compliances."""
        return len(self.parameter_names)

    # ---- graph ---------------------------------------------------------------------------

    def _build(self) -> None:
        u = ca.SX.sym("u", len(self.chain.joints) + WRENCH_SIZE)
        th = ca.SX.sym("theta", 108 + len(self.axes))
        self._functions(u, th, u, th)

    def _functions(self, u: ca.SX, th: ca.SX, u_link: ca.SX, th_e: ca.SX) -> None:
        """The model's CasADi functions of the inputs ``u`` and parameters ``th``, whose
        kinematics read the link inputs ``u_link`` (15 joints, the ankle wrench) and the
        elastic parameters ``th_e``: ``u`` and ``th`` here, expressions of them in a subclass
        (`planecal.calib.model.loaded`: the joints deflected by their loads)."""
        ch = self.chain
        given = ca.SX.sym("deflection", len(self.axes))
        R_fb, p_fb, d = self._leg(u_link, th_e, None)
        y, T = self._upper(u_link, th_e, R_fb, p_fb)
        R_fb2, p_fb2, _ = self._leg(u_link, th_e, given)
        _, T_given = self._upper(u_link, th_e, R_fb2, p_fb2)
        self._fk = ca.Function("fk_" + ch.side, [u, th], [T], ["q", "theta"], ["T_foot_contact"])
        self._f = ca.Function("f_" + ch.side, [u, th], [y], ["q", "theta"], ["y"])
        self._fj = ca.Function(
            "fj_" + ch.side,
            [u, th],
            [y, ca.jacobian(y, u), ca.jacobian(y, th)],
            ["q", "theta"],
            ["y", "dy_dq", "dy_dtheta"],
        )
        self._deflect = ca.Function(
            "deflection_" + ch.side, [u, th], [d], ["q", "theta"], ["deflection"]
        )
        self._fk_given = ca.Function(
            "fk_given_" + ch.side,
            [u, th, given],
            [T_given],
            ["q", "theta", "deflection"],
            ["T_foot_contact"],
        )

    def _placed(self, th, urdf_joint):
        from planecal.calib.model.kinematics import urdf_origin

        k = self.chain.placements.index(urdf_joint)
        M = urdf_origin(self.model, urdf_joint)
        e = th[6 * k : 6 * k + 6]
        R0, p0 = ca.DM(M[:3, :3]), ca.DM(M[:3, 3])
        return R0 @ ca_so3_exp(e[3:6]), p0 + R0 @ e[0:3]

    def _leg(self, u, th, given):
        """Base frame in the foot frame, walking up from the sole, and the deflections (from
        ``c tau``, or the ``given`` ones)."""
        ch, m = self.chain, self.model
        qi = {j: i for i, j in enumerate(ch.joints)}
        f, mom = u[15:18], u[18:21]
        g = ca.DM(self.gravity_in_foot)
        masses = dict(zip(ch.leg_joints, leg_link_masses(m, ch.side)))
        k_of: dict[tuple[str, bool], list[int]] = {(a.joint, a.hip_flex): [] for a in self.axes}
        for i, a in enumerate(self.axes):
            k_of[(a.joint, a.hip_flex)].append(i)
        d: list = [None] * len(self.axes)  # each axis's deflection (CasADi), all set below

        def bend(i, R, p, F, M):
            """Deflection of axis i, turning in frame (R, p) [foot frame], under the loads."""
            if given is not None:
                return given[i]
            a = R[:, self.axes[i].axis]
            tau = ca.dot(a, M - ca.cross(p, F))
            return th[108 + i] * tau

        Rs, ps = self._placed(th, ch.foot_fixed_joint)  # leg 6 -> sole
        R, p = Rs.T, -Rs.T @ ps  # leg link 6 in the foot frame
        F, M = f, mom  # total force and moment about the foot origin on what lies below
        for j in reversed(ch.leg_joints):
            mass, com = masses[j]
            c = p + R @ ca.DM(com)
            F = F + mass * g
            M = M + ca.cross(c, mass * g)
            ax = revolute_axis(m, m.getJointId(j))
            qj = u[qi[j]]
            for i in k_of.get((j, False), []):
                d[i] = bend(i, R, p, F, M)
                qj = qj + d[i]
            R = R @ ca_rot_axis(ax, qj).T  # the joint's frame before its rotation
            for i in reversed(k_of.get((j, True), [])):  # the pelvis-side rotation last
                d[i] = bend(i, R, p, F, M)
                R = R @ ca_rot_axis(self.axes[i].axis, d[i]).T
            Rj, pj = self._placed(th, j)
            R = R @ Rj.T
            p = p - R @ pj
        return R, p, ca.vertcat(*d)

    def _upper(self, u, th, R_fb, p_fb):
        """(z, roll, pitch) and the foot -> contact pose, from the base in the foot frame."""
        from planecal.calib.model.kinematics import urdf_origin
        from planecal.models.lie import ca_z_roll_pitch
        from planecal.models.tree import joint_step

        ch, m = self.chain, self.model
        qi = {j: i for i, j in enumerate(ch.joints)}
        R, p = ca.SX.eye(3), ca.SX.zeros(3)
        for j in ch.upper_joints:
            Rj, pj = self._placed(th, j)
            R, p = joint_step(R, p, Rj, pj, revolute_axis(m, m.getJointId(j)), u[qi[j]])
        Rj, pj = self._placed(th, ch.flange_fixed_joint)
        R_bw, p_bw = R @ Rj, p + R @ pj
        c, pl = th[102:105], th[105:108]
        T_wc = urdf_origin(m, ch.tool_fixed_joint) @ self.contact_in_tool
        R_wc = ca.DM(T_wc[:3, :3]) @ ca_rot_axis(0, c[1]) @ ca_rot_axis(1, c[2])
        p_wc = ca.DM(T_wc[:3, 3]) + ca.DM(T_wc[:3, :3]) @ ca.vertcat(0, 0, c[0])
        P = self.plane_in_foot
        R_fp = ca.DM(P[:3, :3]) @ ca_rot_axis(0, pl[1]) @ ca_rot_axis(1, pl[2])
        p_fp = ca.DM(P[:3, 3]) + ca.DM(P[:3, :3]) @ ca.vertcat(0, 0, pl[0])
        R_fc = R_fb @ R_bw @ R_wc
        p_fc = R_fb @ (p_bw + R_bw @ p_wc) + p_fb
        y = ca_z_roll_pitch(R_fp.T @ R_fc, R_fp.T @ (p_fc - p_fp))
        return y, ca.vertcat(ca.horzcat(R_fc, p_fc), ca.DM([[0, 0, 0, 1]]))

    # ---- evaluation ----------------------------------------------------------------------

    def deflections(self, U: np.ndarray, theta: np.ndarray | None = None) -> np.ndarray:
        """(N, n_axes) deflections [rad] ``c tau`` at postures U (N, 21)."""
        U, theta = self._check_q(U), self._check_theta(theta)
        return np.array(self._deflect.map(U.shape[0])(U.T, theta)).T.reshape(U.shape[0], -1)

    def foot_to_contact_deflected(
        self, u: np.ndarray, theta: np.ndarray | None, deflection_rad: Sequence[float]
    ) -> np.ndarray:
        """4x4 foot -> contact pose with given deflections [rad] (the wrench in u unused)."""
        u, theta = self._check_q(u)[0], self._check_theta(theta)
        d = np.asarray(deflection_rad, dtype=float).ravel()
        if d.shape != (len(self.axes),):
            raise PlanecalError(f"{len(self.axes)} deflections expected; got {d.shape}")
        return np.array(self._fk_given(u, theta, d))

    def _layout(self) -> str:
        return (
            "(elastic): 15 joint angles [rad] in chain order, then the ankle force [N] and "
            "moment [N m] in the sole frame"
        )

    def _input_name(self, column: int) -> str:
        if column < 15:
            return super()._input_name(column)
        return f"ankle wrench component {column - 15} (f_x, f_y, f_z, m_x, m_y, m_z)"


def with_wrenches(Q: np.ndarray, W: np.ndarray) -> np.ndarray:
    """(N, 21) elastic postures from (N, 15) joints [rad] and (N, 6) ankle wrenches [N, N m]."""
    Q, W = np.atleast_2d(np.asarray(Q, float)), np.atleast_2d(np.asarray(W, float))
    if Q.shape[0] != W.shape[0] or Q.shape[1] != 15 or W.shape[1] != WRENCH_SIZE:
        raise PlanecalError(
            f"joints (N, 15) and ankle wrenches (N, 6) must pair up; got {Q.shape} and {W.shape}"
        )
    return np.hstack([Q, W])


def build_elastic_model(
    bench=None,
    chains: Sequence[str] = ("left", "right"),
    robot: pin.Model | None = None,
    hip_flex: Sequence[str] = HIP_FLEX_AXES,
    joint_compliance: Sequence[str] = (),
):
    """Nominal elastic plane-contact model of ``chains`` on a bench (default bench): each chain
    with its compliant axes and gravity in its sole frame from the bench's standing feet.

    Args:
        bench: the nominal bench (default: the default bench).
        chains: chain sides.
        robot: the nominal robot (default: nominal TALOS).
        hip_flex: the passive hip rotation axes ("y", "x") of each leg that get a compliance.
        joint_compliance: leg joints (URDF names, either side) with compliance along their axis.
    """
    from planecal.calib.model.plane_contact import PlaneContactModel
    from planecal.models import Bench, get_chain, load_pinocchio_model

    bench = bench or Bench()
    robot = robot if robot is not None else load_pinocchio_model()
    out = {}
    for s in chains:
        own = [j for j in joint_compliance if j in get_chain(s).leg_joints]
        axes = compliant_axes(s, hip_flex, own, robot)
        g = bench.foot_in_world(s)[:3, :3].T @ np.array([0.0, 0.0, -STANDARD_GRAVITY_M_S2])
        out[s] = ElasticChainModel(
            s, bench.plane_in_foot(s), bench.contact_in_tool(s), robot, axes, g
        )
    return PlaneContactModel(out)
