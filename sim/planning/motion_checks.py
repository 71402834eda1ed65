"""The certificate's checks of planned postures: limits, gravity torques, clearances and the
centre of pressure (the base of `planecal.sim.planning.motion.MotionPlanner`)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from planecal.models import TABLE_PLANE
from planecal.sim.planning.collision import TABLE_NAME, CollisionScene
from planecal.sim.planning.motion_types import MotionLimitsConfig, MotionTimingConfig
from planecal.sim.planning.planning_model import PlanningModel
from planecal.sim.planning.support import polygon_margin_m
from planecal.sim.planning.zmp import feet_wrenches, floor_cop

PATH_TORQUE_RATIO = 0.95
"""Largest gravity torque of the torso's and the touching arm's joints (fraction of the effort
limit) along the motion: MuJoCo clamps the servo at the limit, and a saturated torso or arm
sags onto the table (every transfer pose over 100 % for the torso hit the table at 100-370 N in
a quick campaign; the played ones held 43-98 %)."""
CLEARANCE_CAP_M = 0.01
"""Clearances are computed exactly below this [m] (the reported worst clearance is capped)."""


def _from(fixed: str) -> str:
    """Where a hand is: "over the table", or "from board <name>" (a further plane's)."""
    return "over the table" if fixed == TABLE_NAME else f"from board {fixed!r}"


class MotionChecks:
    """What a planned motion's postures are held to; `MotionPlanner` provides the planning
    model, the clearance scene, the limits and the support polygon."""

    planning: PlanningModel
    collision: CollisionScene
    limits: MotionLimitsConfig
    o: MotionTimingConfig
    support: np.ndarray
    dense: bool
    _data: pin.Data
    _effort: np.ndarray
    _support_normals: np.ndarray

    def _postures_fault(
        self, postures: list[np.ndarray], side: str, touching: str | None, worst: dict
    ) -> tuple[str, str] | None:
        """Limits and torques of every posture first, then their clearances."""
        r = self.planning
        names = [j for j in r.joint_names if j.startswith(("torso_", f"arm_{side}_"))]
        idx = [r.idx_v(j) for j in names]
        margin = self.limits.joint_margin_rad
        for q in postures:
            bad = [j for j in r.out_of_limits(q, margin) if not j.startswith("gripper")]
            if bad:
                return "motion_joint_limit", (
                    f"the path comes within {1e3 * margin:.0f} mrad of the limits of {bad}"
                )
            tau = pin.computeGeneralizedGravity(r.model, self._data, q)
            ratios = np.abs(tau[idx] / self._effort[idx])
            worst["torque"] = max(worst["torque"], float(ratios.max()))
            k = int(np.argmax(ratios))
            if ratios[k] > PATH_TORQUE_RATIO:
                return "motion_torque", (
                    f"{names[k]} at {100 * ratios[k]:.0f} % of its effort limit on the path"
                )
        cap = max(CLEARANCE_CAP_M, self.limits.clearance_m)
        hand_cap = None if touching else self.limits.hand_table_clearance_m
        for q in postures:
            c = self.collision.clearance(
                q, touching, cap_m=cap, hand_cap_m=hand_cap, dense=self.dense
            )
            worst["clear"] = min(worst["clear"], c.min_m)
            if c.hand_table_m < self.limits.hand_table_clearance_m:
                return "motion_collision", (
                    f"{c.hand_table_pair[0]} "
                    f"{1e3 * c.hand_table_m:.0f} mm " + _from(c.hand_table_pair[1]) + " "
                    f"in the free motion (< "
                    f"{1e3 * self.limits.hand_table_clearance_m:.0f})"
                )
            if c.self_m < self.limits.clearance_m:
                return "motion_collision", (
                    f"{c.self_pair[0]} and {c.self_pair[1]} "
                    f"{1e3 * c.self_m:.1f} mm apart on the path"
                )
            if c.table_m < self.limits.clearance_m:
                return "motion_collision", (
                    f"{c.table_pair[0]} {1e3 * c.table_m:.1f} mm "
                    + _from(c.table_pair[1]).replace("over", "from")
                    + " on the path"
                )
        return None

    def _cop_fault(
        self, samples: list[np.ndarray], dt: float, worst: dict
    ) -> tuple[str, str] | None:
        """The centre of pressure of the timed samples (inertia included) inside the feet."""
        if len(samples) < 3:
            return None
        T = dt * (len(samples) - 1)
        gravity, inertia = feet_wrenches(self.planning.model, self._data, samples)
        for g, i in zip(gravity, inertia):
            m = self._cop_margin(pin.Force(g.vector + i.vector / T**2), worst)
            if m < self.limits.cop_margin_m:
                return "motion_balance", (
                    f"centre of pressure {1e3 * m:.1f} mm inside the feet "
                    f"on the path (< {1e3 * self.limits.cop_margin_m:.0f})"
                )
        return None

    def _cop_margin(self, wrench_world: pin.Force, worst: dict) -> float:
        """Margin [m] inside the feet of the floor centre of pressure of a world wrench the feet
        apply (`floor_cop`), kept in ``worst``."""
        m = polygon_margin_m(self.support, floor_cop(wrench_world), self._support_normals)
        worst["cop"] = min(worst["cop"], m)
        return m

    def _goal_cop_fault(
        self, q_goal: np.ndarray, side: str, worst: dict, plane: str = TABLE_PLANE
    ) -> tuple[str, str] | None:
        """At the goal under the target contact force: the plane pushes the hand along its
        normal (the table: up; a wall: horizontally, whose moment about the floor shifts the
        centre of pressure by about F h / (M g), h the hand's height, where a vertical push
        shifts it by F d / (M g), d the hand's horizontal distance)."""
        r = self.planning
        zero = np.zeros(r.nv)
        tau_g = pin.rnea(r.model, self._data, q_goal, zero, zero)[:6].copy()
        g = pin.XYZQUATToSE3(q_goal[:7]).act(pin.Force(tau_g)).vector
        p_hand = r.contact_pose(q_goal, side)[:3, 3]
        f = self.o.target_force_n * r.bench.plane_in_world(plane)[:3, 2]
        m = self._cop_margin(pin.Force(g - np.r_[f, np.cross(p_hand, f)]), worst)
        if m < self.limits.cop_margin_m:
            return "motion_balance", (
                f"centre of pressure {1e3 * m:.1f} mm inside the feet "
                f"at the goal under {self.o.target_force_n:.0f} N"
                + ("" if plane == TABLE_PLANE else f" on the {plane}")
            )
        return None
