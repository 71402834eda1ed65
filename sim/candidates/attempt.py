"""One candidate attempt: seeded random draw, contact IK, then the feasibility checks.

Each attempt is a pure function of (seed, chain, target, attempt index): its own random stream
(``numpy.random.default_rng([seed, chain, target, index])``), so a pool is the same whatever the
number of workers or the order in which they finish.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from planecal.core.errors import PlanecalError
from planecal.models import CHAIN_NAMES, TABLE_PLANE, Bench
from planecal.models.statics import arm_torque_ratio
from planecal.sim.candidates.posture_ik import REVERSED_STATUS, PoolIKConfig, PostureIK
from planecal.sim.config import ContactConfig
from planecal.sim.planning.collision import CollisionScene
from planecal.sim.planning.motion import MotionPlanner
from planecal.sim.planning.motion_types import (
    MOTION_REJECTIONS,
    ContactMotion,
    MotionCheck,
    MotionLimitsConfig,
)
from planecal.sim.planning.planning_model import PlanningModel

ACCEPTED = "accepted"
IK_REASONS = {
    "Infeasible_Problem_Detected": "ik_infeasible",
    "Maximum_Iterations_Exceeded": "ik_iteration_limit",
    "Maximum_WallTime_Exceeded": "ik_time_budget",
    "Maximum_CpuTime_Exceeded": "ik_time_budget",
    REVERSED_STATUS: "ik_hand_reversed",
}
"""IPOPT statuses with a reason of their own; any other failure to converge is ``ik_failed``."""
REJECTIONS = (
    "ik_infeasible",
    "ik_iteration_limit",
    "ik_hand_reversed",
    "ik_time_budget",
    "ik_failed",
    "joint_limits",
    "com_margin",
    "torque_limit",
    "self_collision",
    "table_collision",
    *MOTION_REJECTIONS,
)
"""Rejection reasons, in the order the checks run (an attempt counts under its first failure)."""
RESIDUAL_TOLERANCE = 1e-9
"""Largest accepted violation [m, rad] of the IK's equality constraints (feet and contact)."""
BOUND_TOLERANCE_RAD = 1e-7
"""Slack on the joint-limit margin for IPOPT's bound relaxation (1e-8 relative)."""


@dataclass(frozen=True)
class AttemptConfig:
    """IK settings plus the acceptance thresholds of the checks that follow it."""

    ik: PoolIKConfig = PoolIKConfig()
    min_clearance_m: float = 0.005
    max_torque_ratio: float = 0.85
    """Largest gravity torque of the touching arm's joints over their effort limits: the
    controller refuses postures above 1, and the approach pose and the contact force need
    some headroom."""
    motion: MotionLimitsConfig | None = MotionLimitsConfig()
    """What the contact's planned motion must keep to (`planecal.sim.planning.motion`); None:
    the final posture alone is checked."""

    def __post_init__(self):
        if self.ik.max_torque_ratio > self.max_torque_ratio:
            raise PlanecalError(
                f"the IK's torque bound {self.ik.max_torque_ratio} exceeds the "
                f"check's {self.max_torque_ratio}: it must be at most as large"
            )


@dataclass(frozen=True)
class Attempt:
    """The outcome of one attempt (q and base_pose are NaN when the IK returned nothing)."""

    chain: str
    target: int
    index: int
    outcome: str
    ik_status: str
    q: np.ndarray
    base_pose: np.ndarray
    ik_residual: float
    com_margin_m: float
    clearance_m: float
    yaw_rad: float
    iterations: int
    solve_s: float
    """IPOPT solve time [s] (wall)."""
    check_s: float = 0.0
    """Time [s] of the checks after the IK (limits, balance, collisions)."""
    cpu_s: float = 0.0
    """CPU time [s] of the whole attempt in its process (less sensitive to a loaded machine)."""

    @property
    def accepted(self) -> bool:
        """Whether the attempt passed every check (its posture joins the pool)."""
        return self.outcome == ACCEPTED


def attempt_rng(seed: int, chain: str, target: int, index: int) -> np.random.Generator:
    """The random stream of one attempt."""
    return np.random.default_rng([int(seed), CHAIN_NAMES.index(chain), int(target), int(index)])


class CandidateSampler:
    """Runs attempts: one IK solver per chain and plane (built on first use) and one collision
    scene (the table and the bench's further planes)."""

    def __init__(self, bench: Bench | None = None, settings: AttemptConfig | None = None):
        self.bench = bench or Bench()
        self.settings = settings or AttemptConfig()
        self.scene = CollisionScene(self.bench)
        self._ik: dict[tuple[str, str], PostureIK] = {}
        self._planner: MotionPlanner | None = None

    def ik(self, chain: str, plane: str = TABLE_PLANE) -> PostureIK:
        """The posture IK of ``chain`` on contact plane ``plane``, built on first use and kept."""
        if (chain, plane) not in self._ik:
            self._ik[chain, plane] = PostureIK(chain, self.bench, self.settings.ik, plane=plane)
        return self._ik[chain, plane]

    def attempt(
        self,
        chain: str,
        target: int,
        target_xy: np.ndarray,
        index: int,
        seed: int,
        plane: str = TABLE_PLANE,
    ) -> Attempt:
        """Draw, solve and check attempt ``index`` at target ``target`` of ``chain``
        (``target_xy`` [m] in the frame of contact plane ``plane``)."""
        cpu0 = time.process_time()
        ik = self.ik(chain, plane)
        sol = ik.solve(
            np.asarray(target_xy, dtype=float),
            ik.random_draw(attempt_rng(seed, chain, target, index)),
        )
        clearance = np.nan
        t0 = time.perf_counter()
        outcome = self._ik_outcome(sol.status, sol.residual)
        if outcome is None:
            outcome, clearance = self._check(chain, ik, sol, plane)
        return Attempt(
            chain,
            int(target),
            int(index),
            outcome,
            sol.status,
            sol.q,
            sol.base_pose,
            sol.residual,
            sol.com_margin_m,
            clearance,
            sol.yaw_rad,
            sol.iterations,
            sol.solve_s,
            time.perf_counter() - t0,
            time.process_time() - cpu0,
        )

    @staticmethod
    def _ik_outcome(status: str, residual: float) -> str | None:
        """Rejection of the IK result, or None when its point satisfies the equalities."""
        if residual <= RESIDUAL_TOLERANCE and np.isfinite(residual):
            return None  # a feasible point is a candidate whatever IPOPT's optimality verdict
        return IK_REASONS.get(status, "ik_failed")

    def _check(self, chain: str, ik: PostureIK, sol, plane: str) -> tuple[str, float]:
        q_free = sol.q[ik.free]
        if np.any(q_free < ik.lower - BOUND_TOLERANCE_RAD) or np.any(
            q_free > ik.upper + BOUND_TOLERANCE_RAD
        ):
            return "joint_limits", np.nan
        if sol.com_margin_m < self.settings.ik.com_margin_m - RESIDUAL_TOLERANCE:
            return "com_margin", np.nan
        q_ff = np.r_[sol.base_pose, sol.q]
        if (
            arm_torque_ratio(self.scene.model, self.scene.data, q_ff, chain)
            > self.settings.max_torque_ratio
        ):
            return "torque_limit", np.nan
        c = self.scene.clearance(q_ff, chain)
        if c.self_m < self.settings.min_clearance_m:
            return "self_collision", c.min_m
        if c.table_m < self.settings.min_clearance_m:
            return "table_collision", c.min_m
        if self.settings.motion is not None:
            check = self.motion_check(chain, q_ff, plane)
            if not check.ok:
                return check.reason, c.min_m
        return ACCEPTED, c.min_m

    def motion_check(
        self, chain: str, q_free_flyer: np.ndarray, plane: str = TABLE_PLANE
    ) -> MotionCheck:
        """Plan and certify the motion the experiment will play to this posture (its hand on
        contact plane ``plane``)."""
        if self._planner is None:
            self._planner = MotionPlanner(
                PlanningModel(bench=self.bench), ContactConfig(), self.scene, self.settings.motion
            )
        plan = self._planner.plan(chain, np.asarray(q_free_flyer, dtype=float), plane=plane)
        return plan.check if isinstance(plan, ContactMotion) else plan
