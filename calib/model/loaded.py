"""Joint compliance under the static joint torques: the elastic (hip-flex) model plus groups of
joints whose transmission yields.

A joint whose encoder reads the motor side of a yielding transmission (a harmonic drive's
flexspline, a belt) reads ``q`` while its link sits at ``q - c tau``: ``tau`` the torque it
carries (`planecal.calib.model.joint_loads`, RNEA at the logged posture under gravity, the hand's
contact force and the floor's reactions) and ``c`` its compliance [rad/(N m)]. A group of joints
(the chain's leg, the torso, the arm, or a single joint) shares one ``c``; ``c > 0`` is a joint
that yields. The torque is computed once per posture from the nominal model (first order in the
deflections, which are milliradians), so it is an input of the posture, not of the parameters.

A backlash group instead turns each of its joints by ``-b sign(tau)`` (``b`` [rad]): a gear
train resting on the side of its play that the load pushes it to.

A posture of this model is ``u = (q, f, m, tau)``: the 15 chain joints [rad], the ankle wrench
(`planecal.calib.model.elastic`), then the 15 chain joints' torques [N m], all in chain order.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np
import pinocchio as pin

from planecal.calib.model.elastic import WRENCH_SIZE, CompliantAxis, ElasticChainModel
from planecal.core.errors import PlanecalError
from planecal.models import get_chain
from planecal.models.chains import TORSO_JOINTS

TORQUE_SIZE = 15
"""Joint torques per posture [N m], one per chain joint in chain order."""
GROUP_KINDS = ("compliance", "backlash")
"""``compliance``: ``dq = -c tau`` [rad/(N m)]; ``backlash``: ``dq = -b sign(tau)`` [rad]."""
GROUP_NAMES = ("legs", "torso", "arm", "joints")
"""Joint groups by name: the chain's leg, the torso, the chain's arm, or every chain joint alone."""


@dataclass(frozen=True)
class JointGroup:
    """Joints sharing one compliance (or one backlash).

    Attributes:
        name: parameter prefix (``<side>_legs``, ``torso``, ``arm_<side>``, or a URDF joint).
        joints: the chain joints it turns (URDF names).
        kind: one of `GROUP_KINDS`.
    """

    name: str
    joints: tuple[str, ...]
    kind: str = "compliance"

    def __post_init__(self):
        if self.kind not in GROUP_KINDS:
            raise PlanecalError(f"joint group kind must be one of {GROUP_KINDS}; got {self.kind!r}")
        if not self.joints:
            raise PlanecalError(f"joint group {self.name!r} has no joints")

    @property
    def parameter(self) -> str:
        """Its parameter name, ``<name>.compliance`` or ``<name>.backlash``."""
        return f"{self.name}.{self.kind}"


def joint_groups(
    side: str, names: Sequence[str], kind: str = "compliance"
) -> tuple[JointGroup, ...]:
    """The groups of chain ``side`` named in ``names`` (each of `GROUP_NAMES`).

    "legs" is the chain's own leg (the other leg is not in the chain), "arm" the chain's arm 1-7,
    "joints" one group per chain joint but the ankle roll (which the floor-reaction rule leaves
    unloaded)."""
    chain = get_chain(side)
    bad = [n for n in names if n not in GROUP_NAMES]
    if bad or len(set(names)) != len(tuple(names)):
        raise PlanecalError(f"joint groups must be distinct among {GROUP_NAMES}; got {names!r}")
    out: list[JointGroup] = []
    for n in names:
        if n == "legs":
            out.append(JointGroup(f"{side}_legs", chain.leg_joints, kind))
        elif n == "torso":
            out.append(JointGroup("torso", TORSO_JOINTS, kind))
        elif n == "arm":
            out.append(JointGroup(f"arm_{side}", chain.arm_joints, kind))
        else:
            out += [JointGroup(j, (j,), kind) for j in chain.joints if j != chain.leg_joints[-1]]
    joints = [j for g in out for j in g.joints]
    if len(set(joints)) != len(joints):
        raise PlanecalError(f"joint groups overlap (a joint in two of {tuple(names)})")
    return tuple(out)


class LoadedChainModel(ElasticChainModel):
    """`ElasticChainModel` (hip flex) whose joint groups also yield under their torques.

    Postures ``u = (q, f, m, tau)`` (36 values); parameters ``theta``: 108 geometric, one
    compliance per hip-flex axis, then one per joint group.

    Args:
        side, plane_in_foot, contact_in_tool, model, axes, gravity_in_foot: as
            `ElasticChainModel`.
        groups: the joint groups (`joint_groups`), each joint of the chain in at most one group
            of each kind.
    """

    def __init__(
        self,
        side: str,
        plane_in_foot: np.ndarray,
        contact_in_tool: np.ndarray,
        model: pin.Model | None = None,
        axes: Sequence[CompliantAxis] | None = None,
        groups: Sequence[JointGroup] = (),
        gravity_in_foot: Sequence[float] = (0.0, 0.0, -9.81),
    ):
        chain = get_chain(side)
        self.groups = tuple(groups)
        for kind in GROUP_KINDS:
            joints = [j for g in self.groups if g.kind == kind for j in g.joints]
            outside = [j for j in joints if j not in chain.joints]
            if outside or len(set(joints)) != len(joints):
                raise PlanecalError(
                    f"joint groups of chain {side!r} must hold distinct chain joints per kind; "
                    f"got {[g.name for g in self.groups]}"
                )
        super().__init__(side, plane_in_foot, contact_in_tool, model, axes, gravity_in_foot)

    @property
    def group_names(self) -> tuple[str, ...]:
        """One parameter per joint group (after the hip-flex compliances)."""
        return tuple(g.parameter for g in self.groups)

    @property
    def compliance_names(self) -> tuple[str, ...]:
        """Hip-flex compliances, then the joint groups' parameters."""
        return tuple(a.parameter for a in self.axes) + self.group_names

    @property
    def nq(self) -> int:
        """Inputs per posture: 15 joints, 6 ankle-wrench components, 15 joint torques."""
        return len(self.joint_names) + WRENCH_SIZE + TORQUE_SIZE

    def _build(self) -> None:
        ch = self.chain
        n_e = 108 + len(self.axes)
        u = ca.SX.sym("u", self.nq)
        th = ca.SX.sym("theta", n_e + len(self.groups))
        q, tau = u[:15], u[21:36]
        dq = ca.SX.zeros(15)
        for k, g in enumerate(self.groups):
            mask = ca.DM([1.0 if j in g.joints else 0.0 for j in ch.joints])
            load = tau if g.kind == "compliance" else ca.sign(tau)
            dq = dq - th[n_e + k] * (mask * load)
        u_link = ca.vertcat(q + dq, u[15:21])
        self._functions(u, th, u_link, th[:n_e])

    def _layout(self) -> str:
        return (
            "(loaded): 15 joint angles [rad] in chain order, the ankle force [N] and moment "
            "[N m] in the sole frame, then the 15 joint torques [N m] in chain order"
        )

    def _input_name(self, column: int) -> str:
        if column < 21:
            return super()._input_name(column)
        return f"torque of {self.joint_names[column - 21]}"


def with_torques(U: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """(N, 36) loaded postures from (N, 21) elastic postures and (N, 15) joint torques [N m]."""
    U, tau = np.atleast_2d(np.asarray(U, float)), np.atleast_2d(np.asarray(tau, float))
    if U.shape[0] != tau.shape[0] or U.shape[1] != 15 + WRENCH_SIZE or tau.shape[1] != 15:
        raise PlanecalError(
            f"elastic postures (N, 21) and joint torques (N, 15) must pair up; got {U.shape} "
            f"and {tau.shape}"
        )
    return np.hstack([U, tau])
