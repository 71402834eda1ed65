"""Entry points of the virtual experiment: plan goals on the table, play contacts, hold postures.

Goal postures are whole-body configurations of the planning model whose contact frame lies on
the nominal table (they can come from the candidate pool or from `plan_goal`). The approach pose
lifts the hand along the nominal plane normal, planned with the same model.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from planecal.models import TABLE_PLANE, get_chain
from planecal.models.lie import rot_z, transform
from planecal.sim.config import ContactConfig
from planecal.sim.control.contact import ContactEpisode
from planecal.sim.control.contact_result import ContactResult, TimeSeries
from planecal.sim.planning.collision import CollisionScene
from planecal.sim.planning.motion import MAX_TORQUE_RATIO, MotionPlanner
from planecal.sim.planning.motion_types import ContactMotion, MotionLimitsConfig
from planecal.sim.planning.types import IKSolution
from planecal.sim.robot.sim_robot import SimRobot

Goal = np.ndarray | Mapping[str, float]
"""A planning configuration (nq,) or joint angles [rad] by name (base from the left sole)."""


class TableTarget(NamedTuple):
    """A point of the table top and a preferred gripper yaw, in the nominal plane frame."""

    x_m: float
    y_m: float
    yaw_rad: float


def target_pose(robot: SimRobot, target: TableTarget) -> np.ndarray:
    """4x4 nominal contact-frame pose in the world for a table target."""
    P = robot.planning.bench.table.plane_in_world()
    return P @ transform(rot_z(target.yaw_rad), [target.x_m, target.y_m, 0.0])


YAW_RETRIES_RAD = (0.0, 0.35, -0.35, 0.7, -0.7)
"""Offsets [rad] of the preferred yaw tried in turn when the whole-body IK does not converge
(the yaw about the normal is a preference, the target is the point)."""


def plan_goal(
    robot: SimRobot, side: str, target: TableTarget, q_init: np.ndarray | None = None
) -> IKSolution:
    """Whole-body posture (planning model) putting the contact frame on ``target``."""
    q_init = robot.standing_configuration() if q_init is None else q_init
    for warm in (False, True):
        for dyaw in YAW_RETRIES_RAD:
            pose = target_pose(robot, target._replace(yaw_rad=target.yaw_rad + dyaw))
            start = _nominal_soles_solution(robot, side, pose, q_init) if warm else q_init
            if start is None:
                continue
            sol = robot.ik.solve(side, pose, start)
            if sol.converged and robot.ik.torque_ratio(sol.q, side) <= MAX_TORQUE_RATIO:
                return sol
    return sol


def _nominal_soles_solution(
    robot: SimRobot, side: str, pose: np.ndarray, q_init: np.ndarray
) -> np.ndarray | None:
    """The goal solved with the soles at the bench's standing placements: a warm start for
    the soles the controller really holds (`SimRobot.track_closure`), from which the solve
    from ``q_init`` can diverge (hundreds of mm off after 100 iterations, seen on 1 target in
    40) where this converges."""
    held = [T for _, T in robot.ik.feet]
    try:
        for s in ("left", "right"):
            robot.ik.set_foot_target(s, pin.SE3(robot.planning.bench.foot_in_world(s)))
        sol = robot.ik.solve(side, pose, q_init)
    finally:
        for s, T in zip(("left", "right"), held):
            robot.ik.set_foot_target(s, T)
    return sol.q if sol.converged else None


def goal_configuration(robot: SimRobot, goal: Goal) -> np.ndarray:
    """The planning configuration of a goal given either way."""
    if isinstance(goal, Mapping):
        return robot.planning.configuration(goal, robot.planning.base_from_foot(goal))
    q = np.asarray(goal, dtype=float)
    if q.shape != (robot.planning.nq,):
        from planecal.core.errors import PlanecalError

        raise PlanecalError(
            f"a goal configuration has {robot.planning.nq} values (base xyz + "
            f"quat xyzw + 32 joints); got shape {q.shape}"
        )
    return q


def _failure(side: str, reason: str, detail: str, plane: str = TABLE_PLANE) -> ContactResult:
    return ContactResult(
        False,
        reason,
        detail,
        side,
        None,
        None,
        None,
        None,
        0.0,
        0.0,
        TimeSeries().frozen(),
        plane=plane,
    )


def play_contact(
    robot: SimRobot,
    side: str,
    goal: Goal,
    options: ContactConfig | None = None,
    limits: MotionLimitsConfig | None = None,
    plane: str = TABLE_PLANE,
) -> ContactResult:
    """From the robot's current state, play one contact towards a goal posture whose contact
    frame lies on contact plane ``plane`` (the table, or a further plane of the robot's bench:
    the descent, the admittance and the release go along its normal, the 3-point declaration
    counts the fingertips on its board).

    The motion is planned and certified first (`planecal.sim.planning.motion`, with ``limits``:
    give the candidate pool's, so that the route is the one the pool certified). Returns a
    failure (never raises) when the goal is outside the joint limits, when no certified
    motion exists (a ``motion_*`` reason: nothing is played), or when any phase fails.
    """
    o = options or ContactConfig()
    side = get_chain(side).side
    q_goal = goal_configuration(robot, goal)
    bad = robot.planning.out_of_limits(q_goal)
    bad = [j for j in bad if not j.startswith("gripper")]
    if bad:
        return _failure(side, "joint_limit", f"goal posture outside the limits of {bad}", plane)
    with robot.ik.admitting(q_goal):  # a goal from the pool may lie outside the IK's comfort
        plan = motion_planner(robot, o, limits).plan(side, q_goal, plane=plane)
        if not isinstance(plan, ContactMotion):
            return _failure(side, plan.reason, plan.detail, plane)
        return _play_planned(robot, side, plan, o)


def _play_planned(
    robot: SimRobot, side: str, plan: ContactMotion, o: ContactConfig
) -> ContactResult:
    """Play a certified contact motion (inside the IK's admission of its goal)."""
    if not robot.has_reference:
        robot.stand()
    return ContactEpisode(robot, side, o, plan.plane).run(plan)


def motion_planner(
    robot: SimRobot, o: ContactConfig, limits: MotionLimitsConfig | None = None
) -> MotionPlanner:
    """The robot's planner of contact motions for ``o`` and ``limits`` (built once: the same
    planning model, nominal stance, clearance scene and limits as the candidate pool's
    certificate, so that it picks the same route)."""
    limits = limits or MotionLimitsConfig()
    cache = robot.__dict__.setdefault("_motion_planners", {})
    if (o, limits) not in cache:
        cache[(o, limits)] = MotionPlanner(
            robot.planning, o, CollisionScene(robot.planning.bench), limits
        )
    return cache[(o, limits)]


def play_target(
    robot: SimRobot,
    side: str,
    target: TableTarget,
    options: ContactConfig | None = None,
    limits: MotionLimitsConfig | None = None,
) -> ContactResult:
    """Plan a goal on a table target with the planning model, then play it: the first goal of
    the yaw retries (`YAW_RETRIES_RAD`) whose contact motion is certified, as a pool candidate
    would be; else the first goal's reason (nothing is played)."""
    planner = motion_planner(robot, options or ContactConfig(), limits)
    refused = None
    for dyaw in YAW_RETRIES_RAD:
        sol = plan_goal(robot, side, target._replace(yaw_rad=target.yaw_rad + dyaw))
        if not sol.converged:
            break  # plan_goal has tried the yaws from here on
        with robot.ik.admitting(sol.q):
            check = planner.plan(side, sol.q)
            if isinstance(check, ContactMotion):  # played as certified: not planned again
                return _play_planned(robot, side, check, options or ContactConfig())
        refused = refused or check
    if refused is not None:
        return _failure(side, refused.reason, refused.detail)
    return _failure(
        side,
        "unreachable",
        f"target ({target.x_m:.3f}, {target.y_m:.3f}) m: "
        f"planning error {1e3 * sol.position_error_m:.2f} mm, tilt "
        f"{np.degrees(sol.tilt_error_rad):.3f} deg",
    )
