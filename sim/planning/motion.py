"""The motion a contact plays, planned and certified before the robot moves.

A contact's free motion goes from the standing posture to the transfer posture above the goal
through at most one via posture, each segment a min-jerk joint motion projected on the held soles
(`FreeMotionEpisode.joint_move`), timed by the joint, body and hand speed bounds and the planned
centre of pressure (`planecal.sim.planning.zmp`). The hand then descends along the table normal to
the goal. `MotionPlanner.plan` tries a few routes (`ROUTES`) and certifies each on the nominal
model along the timed path as it will be played: clearances (robot-robot and robot-table, the
touching fingertips included until the descent), the centre of pressure with inertia and, at the
goal, the contact force, inside the feet by a margin, joint limits and the torso's and arm's
gravity torques. The candidate pool keeps only certified candidates and the experiment plays the
same plan (same waypoints, same durations), so that a certified contact fails only for what the
plan cannot see (the true geometry, compliance, contact dynamics, noise).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from planecal.models import TABLE_PLANE, get_chain
from planecal.models.chains import classify_joint
from planecal.sim.planning.motion_checks import MotionChecks
from planecal.sim.planning.motion_segment import free_duration, joint_segment
from planecal.sim.planning.motion_types import (
    ContactMotion,
    MotionCheck,
    MotionLimitsConfig,
    MotionTimingConfig,
)
from planecal.sim.planning.planning_model import PlanningModel
from planecal.sim.planning.stance import standing_configuration
from planecal.sim.planning.support import inward_normals, support_polygon
from planecal.sim.planning.types import WholeBodyIKConfig
from planecal.sim.planning.whole_body_ik import WholeBodyIK

if TYPE_CHECKING:  # an annotation only: planecal.sim.config checks the scene's hip flexibility
    from planecal.sim.config import ContactConfig

MAX_TORQUE_RATIO = 1.0
"""Largest gravity torque of an arm joint, as a fraction of its effort limit, that a goal or
transfer posture may need (above it the servo saturates and the arm sags)."""
TRANSFER_TOL = (1e-4, 1e-3)
"""Accuracy ([m], [rad]) the transfer pose needs: it only has to be above the goal."""
MAX_SOLE_ERROR_M = 1e-5
"""Largest sole error [m, rad] a certified motion's waypoints may leave (the welds absorb ~um)."""
CHECK_PER_WAYPOINT = 2
"""Checked samples per waypoint interval (25 ms: under 15 mm of hand travel at full speed)."""
RAISED_M = 0.15
"""Extra height [m] of the raised route's via pose above the transfer pose."""
DESCENT_SAMPLES = 12
"""Checked postures of the descent from the transfer pose to the goal."""
ROUTES = ("direct", "arm_first", "body_first", "raised")
"""Routes tried in turn: straight to the transfer posture; the arms first, then the legs and
torso; the legs and torso first, then the arms; through a pose with the hand `RAISED_M` higher
(over the table's edge)."""


class MotionPlanner(MotionChecks):
    """Plans and certifies contact motions on a planning model (no MuJoCo).

    Args:
        planning: the controller's model (nominal for the pool and the experiment).
        options: the contact state machine's knobs; the plan reads its `MotionTimingConfig`.
        collision: clearance queries of the nominal scene
            (`planecal.sim.planning.collision.CollisionScene`).
        limits: what a certified motion keeps to.
        support: (k, 2) support polygon (CCW, world) the centre of pressure is checked against
            (default: the nominal footprints' hull).
        dense: the reference certificate: every pair's distance computed exactly at every
            sample and the soles projected by the general IK step (the fast one skips the pairs
            its bounds prove far and solves the projection's diagonal KKT system); the tests
            and ``scripts/verify_pool.py`` check the fast one against it.
    """

    def __init__(
        self,
        planning: PlanningModel,
        options: ContactConfig,
        collision,
        limits: MotionLimitsConfig | None = None,
        support: np.ndarray | None = None,
        dense: bool = False,
    ):
        self.planning = planning
        self.dense = dense
        self.o = MotionTimingConfig.of(options)
        self.collision = collision
        self.limits = limits = limits or MotionLimitsConfig()
        self.ik = WholeBodyIK(
            planning, WholeBodyIKConfig(limit_margin_rad=limits.joint_margin_rad), reference=dense
        )
        if support is None:
            support = support_polygon(planning.bench).vertices_xy_m
        self.support = np.asarray(support, dtype=float)
        self._support_normals = inward_normals(self.support)
        self._stance: np.ndarray | None = None
        self._data = planning.model.createData()
        self._effort = planning.model.effortLimit.copy()

    # ---- postures ------------------------------------------------------------------------

    def standing_configuration(self) -> np.ndarray:
        """The stance every contact starts from (`SimRobot.standing_configuration`; computed
        once: the same projection from the same posture)."""
        if self._stance is None:
            self._stance = standing_configuration(self.planning, self.ik)
        return self._stance.copy()

    def transfer_posture(self, side: str, q_goal: np.ndarray, plane: str = TABLE_PLANE):
        """The posture with the hand off the goal along the contact plane's normal (``plane``:
        the table or a further plane of the bench), at the transfer
        height (lower when the arm cannot reach higher), from the goal's IK branch; or the
        rejection (reason, detail). The arm alone lifts the hand where it can: the descent is
        then an arm motion, with the body and the CoM where the goal has them (a whole-body
        transfer pose left the body to be pulled to the goal's during the descent, and two
        contacts in 59 tipped the centre of pressure out of the feet there)."""
        T_goal = self.planning.contact_pose(q_goal, side)
        n = self.planning.bench.plane_in_world(plane)[:3, 2]
        o = self.o
        arm_only = self.ik.active_indices(side, get_chain(side).arm_joints)
        with self.ik.admitting(q_goal, com_margin_m=0.0):
            for active in (arm_only, None):
                for fraction in (1.0, 0.75, 0.5):
                    height = max(o.approach_height_m, fraction * o.transfer_height_m)
                    T = T_goal.copy()
                    T[:3, 3] += height * n
                    sol = self.ik.solve(
                        side,
                        T,
                        q_goal,
                        tol_m=TRANSFER_TOL[0],
                        tol_rad=TRANSFER_TOL[1],
                        active=active,
                    )
                    if sol.converged and self.ik.torque_ratio(sol.q, side) <= MAX_TORQUE_RATIO:
                        gap = self._body_gap(sol.q, q_goal)
                        if gap <= self.limits.descent_body_rad:
                            return sol.q
                        return (
                            "motion_unreachable",
                            f"the transfer pose needs the body "
                            f"{gap:.2f} rad from the goal's (> "
                            f"{self.limits.descent_body_rad})",
                        )
        if not sol.converged:
            return (
                "motion_unreachable",
                f"no transfer pose {1e3 * height:.0f} mm above the "
                f"goal (error {1e3 * sol.position_error_m:.2f} mm)",
            )
        return (
            "motion_torque",
            f"the transfer pose needs "
            f"{100 * self.ik.torque_ratio(sol.q, side):.0f} % of an arm "
            f"joint's effort limit",
        )

    def _body_gap(self, q: np.ndarray, q_goal: np.ndarray) -> float:
        r = self.planning
        body = np.r_[
            np.arange(6),
            [r.idx_v(j) for j in r.joint_names if classify_joint(j).role in ("leg", "torso")],
        ]
        return float(np.abs(pin.difference(r.model, q, q_goal)[body]).max())

    def _via(
        self,
        route: str,
        side: str,
        q_start: np.ndarray,
        q_transfer: np.ndarray,
        plane: str = TABLE_PLANE,
    ) -> list[np.ndarray]:
        """The waypoints of a route (the last is the transfer posture; the raised route's via
        pose is `RAISED_M` further off the contact plane along its normal)."""
        if route == "direct":
            return [q_transfer]
        r = self.planning
        if route == "raised":
            T = r.contact_pose(q_transfer, side)
            T[:3, 3] += RAISED_M * r.bench.plane_in_world(plane)[:3, 2]
            sol = self.ik.solve(side, T, q_transfer, tol_m=TRANSFER_TOL[0], tol_rad=TRANSFER_TOL[1])
            return [sol.q, q_transfer] if sol.converged else []
        arms = [r.idx_q(j) for j in r.joint_names if classify_joint(j).role == "arm"]
        if route == "arm_first":  # the arms to their transfer angles, the body still standing
            q = q_start.copy()
            q[arms] = q_transfer[arms]
        else:  # the body to its transfer posture, the arms still at the stance
            q = q_transfer.copy()
            q[arms] = q_start[arms]
        return [self.ik.project(q), q_transfer]

    # ---- plan and certify ----------------------------------------------------------------

    def plan(
        self,
        side: str,
        q_goal: np.ndarray,
        q_start: np.ndarray | None = None,
        plane: str = TABLE_PLANE,
    ) -> ContactMotion | MotionCheck:
        """The first certified route from ``q_start`` (default: the stance) to a contact at
        ``q_goal`` on contact plane ``plane``, or why there is none (the checks every route
        shares fail, or the direct route's first failure: what a straight motion would
        meet)."""
        side = get_chain(side).side
        q_start = self.standing_configuration() if q_start is None else q_start
        margin = self.limits.joint_margin_rad
        bad = [
            j for j in self.planning.out_of_limits(q_goal, margin) if not j.startswith("gripper")
        ]
        if bad:
            return MotionCheck(
                False,
                "motion_joint_limit",
                f"goal within {1e3 * margin:.0f} mrad of the limits of {bad}",
            )
        q_transfer = self.transfer_posture(side, q_goal, plane)
        if isinstance(q_transfer, tuple):
            return MotionCheck(False, *q_transfer)
        worst = {"cop": np.inf, "clear": np.inf, "torque": 0.0}
        shared = self._descent_fault(side, q_transfer, q_goal, worst, plane)
        if shared:
            return self._verdict(shared, "", worst)
        first: MotionCheck | None = None
        with self.ik.admitting(q_goal):
            for route in ROUTES:
                way = self._via(route, side, q_start, q_transfer, plane)
                if not way:
                    continue
                durations, prev = [], q_start
                for q in way:
                    durations.append(
                        free_duration(self.ik, self.o, prev, q, side, self.support, data=self._data)
                    )
                    prev = q
                w = dict(worst)
                check = self._verdict(self._route_fault(side, q_start, way, durations, w), route, w)
                if check.ok:
                    return ContactMotion(
                        side, q_goal.copy(), q_transfer, tuple(way), tuple(durations), check, plane
                    )
                first = first or check
        assert first is not None  # the direct route always has its waypoint
        return first

    @staticmethod
    def _verdict(fault: tuple[str, str] | None, route: str, worst: dict) -> MotionCheck:
        reason, detail = fault or ("ok", "motion certified")
        return MotionCheck(
            fault is None, reason, detail, route, worst["cop"], worst["clear"], worst["torque"]
        )

    def certify(
        self,
        side: str,
        q_start: np.ndarray,
        waypoints: list[np.ndarray],
        durations_s: list[float],
        q_goal: np.ndarray,
        route: str = "",
        plane: str = TABLE_PLANE,
    ) -> MotionCheck:
        """Check a timed motion as it will be played (see the module docstring)."""
        worst = {"cop": np.inf, "clear": np.inf, "torque": 0.0}
        fault = self._descent_fault(side, waypoints[-1], q_goal, worst, plane) or self._route_fault(
            side, q_start, waypoints, durations_s, worst
        )
        return self._verdict(fault, route, worst)

    def _descent_fault(
        self,
        side: str,
        q_transfer: np.ndarray,
        q_goal: np.ndarray,
        worst: dict,
        plane: str = TABLE_PLANE,
    ) -> tuple[str, str] | None:
        """What every route shares: the goal's centre of pressure under the contact force
        (along the contact plane's normal), the transfer and the descent postures (limits,
        torques, then clearances, the touching fingertips on the bench's planes allowed)."""
        fault = self._goal_cop_fault(q_goal, side, worst, plane)
        if fault:
            return fault
        model = self.planning.model
        descent = [
            self.ik.project(pin.interpolate(model, q_transfer, q_goal, s), iterations=3)
            for s in np.linspace(0.0, 1.0, DESCENT_SAMPLES + 1)
        ]
        return self._postures_fault(descent, side, side, worst)

    def _route_fault(
        self,
        side: str,
        q_start: np.ndarray,
        waypoints: list[np.ndarray],
        durations_s: list[float],
        worst: dict,
    ) -> tuple[str, str] | None:
        """The free motion's timed samples: the soles held, the centre of pressure with
        inertia, limits and torques, then (the dearest) clearances with every table pair."""
        samples = []
        for times, way in self._segments(q_start, waypoints, durations_s):
            sole = max(self.ik.sole_error(q) for q in way)
            if sole > MAX_SOLE_ERROR_M:
                return "motion_joint_limit", (
                    f"the legs cannot hold the soles along the path (error {1e3 * sole:.2f} mm)"
                )
            # the inertia from the waypoints: the servos smooth the linear pieces between them
            fault = self._cop_fault(way, times[1] - times[0], worst)
            if fault:
                return fault
            samples += self._between(way)
        return self._postures_fault(samples, side, None, worst)

    def _segments(self, q_start, waypoints, durations_s):
        prev = q_start
        for q_to, T in zip(waypoints, durations_s):
            yield joint_segment(self.ik, prev, q_to, T)
            prev = q_to

    def _between(self, way: list[np.ndarray]) -> list[np.ndarray]:
        model = self.planning.model
        return [
            pin.interpolate(model, way[k], way[k + 1], (i + 1) / CHECK_PER_WAYPOINT)
            for k in range(len(way) - 1)
            for i in range(CHECK_PER_WAYPOINT)
        ]

    def free_samples(self, q_start: np.ndarray, waypoints, durations_s) -> list[np.ndarray]:
        """The postures the free motion's check visits: the played reference (sole-projected
        waypoints, linear between them) every ``WAYPOINT_S / CHECK_PER_WAYPOINT``."""
        samples = [q_start]
        for _, way in self._segments(q_start, waypoints, durations_s):
            samples += self._between(way)
        return samples
