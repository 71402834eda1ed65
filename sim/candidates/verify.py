"""Re-verify every candidate of a pool with code the generator does not use.

- contact: the calibration's own CasADi chain model (`planecal.calib.build_model`) at nominal
  parameters, foot sole -> contact frame in the table-plane frame: height, roll and pitch within
  1e-6 m / 1e-6 rad, in-plane position at the candidate's target within 1e-6 m;
- feet, balance, collisions: MuJoCo (`MujocoCheck`): both soles at the bench's standing
  placement within 1e-6, the CoM's ground projection inside the feet's full support polygon by
  the configured margin, no contact closer than the minimum clearance (less MuJoCo's ~um
  precision, `CLEARANCE_TOLERANCE_M`) but the touching fingertips on the table;
- joint limits with the margin, from MuJoCo's joint ranges (the URDF's);
- the touching arm's static gravity torques within ``max_torque_ratio`` of the effort limits,
  from MuJoCo's bias forces and joint force ranges (the generator uses Pinocchio);
- optionally (`verify_motions`), each row's motion re-certified by the reference certificate
  (`MotionPlanner(dense=True)`: every pair's distance exact at every sample, the general IK
  step): the fast certificate the generator uses must not have let through a motion it refuses.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from planecal.calib.design.pool import Pool
from planecal.calib.model.plane_contact import build_model
from planecal.models import Bench
from planecal.sim.candidates.config import CandidatesConfig
from planecal.sim.candidates.mujoco_check import MujocoCheck
from planecal.sim.config import ContactConfig
from planecal.sim.planning.collision import CollisionScene
from planecal.sim.planning.motion import MotionPlanner
from planecal.sim.planning.motion_types import ContactMotion
from planecal.sim.planning.planning_model import PlanningModel
from planecal.sim.planning.support import support_polygon

CONTACT_TOLERANCE = 1e-6
"""[m] and [rad]: the issue's re-check bound on the contact frame and the feet."""
CLEARANCE_TOLERANCE_M = 1e-5
"""MuJoCo's distances (float32 mesh data) run a few um low: a pair at 5.000076 mm for coal and for
an exact QP on the hull vertices reads 4.998 mm in MuJoCo (measured on the paper pool)."""
_SLACK = 1e-9


@dataclass
class PoolVerification:
    """Worst values over the pool and every row that fails a check, with why."""

    n: int = 0
    contact_max: float = 0.0
    """Largest |height| [m], |roll|, |pitch| [rad] of a contact frame in the plane frame."""
    target_error_max_m: float = 0.0
    feet_error_max: float = 0.0
    """Largest sole placement error (translation [m] or rotation matrix entry)."""
    com_margin_min_m: float = np.inf
    clearance_min_m: float = np.inf
    """Smallest contact distance MuJoCo saw below the margin (+inf: none)."""
    joint_margin_min_rad: float = np.inf
    arm_torque_ratio_max: float = 0.0
    """Largest gravity torque of a touching arm's joint over its effort limit."""
    failures: list[tuple[int, str]] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """Whether the pool is not empty and no row failed a check."""
        return self.n > 0 and not self.failures

    def to_json_dict(self) -> dict:
        """Report entry: the worst values and the first 50 failures with their count."""
        return {
            "candidates": self.n,
            "ok": self.ok,
            "contact_max": self.contact_max,
            "target_error_max_m": self.target_error_max_m,
            "feet_error_max": self.feet_error_max,
            "com_margin_min_m": self.com_margin_min_m,
            "clearance_min_m": self.clearance_min_m,
            "joint_margin_min_rad": self.joint_margin_min_rad,
            "arm_torque_ratio_max": self.arm_torque_ratio_max,
            "failures": [{"row": r, "why": w} for r, w in self.failures[:50]],
            "n_failures": len(self.failures),
        }


def verify_pool(
    pool: Pool, config: CandidatesConfig, bench: Bench | None = None
) -> PoolVerification:
    """Check every row of ``pool`` against ``config``'s margins (see the module docstring)."""
    bench = bench or Bench()
    rep = PoolVerification(n=len(pool))
    model = build_model(bench, chains=tuple(sorted(set(pool.chain.tolist()))))
    for side, (Q, rows) in pool.chain_postures().items():
        cm = model.chain(side)
        y = np.abs(cm.measure(Q))
        rep.contact_max = max(rep.contact_max, float(y.max()))
        for k, r in enumerate(rows):
            if y[k].max() > CONTACT_TOLERANCE:
                rep.failures.append((int(r), f"contact frame off the plane by {y[k].max():.3g}"))
            xy = cm.plane_to_contact(Q[k])[:2, 3]
            err = float(np.linalg.norm(xy - pool.targets[pool.target[r]]))
            rep.target_error_max_m = max(rep.target_error_max_m, err)
            if err > CONTACT_TOLERANCE:
                rep.failures.append((int(r), f"contact {err:.3g} m from its target"))
    _check_with_mujoco(pool, config, bench, rep)
    return rep


def verify_motions(
    pool: Pool, config: CandidatesConfig, rows, bench: Bench | None = None
) -> list[tuple[int, str]]:
    """Re-plan the motion of each of ``rows`` with the reference certificate; (row, why) for
    each one it refuses (empty: the fast certificate's verdicts stand)."""
    bench = bench or Bench()
    planning = PlanningModel(bench=bench)
    planner = MotionPlanner(
        planning, ContactConfig(), CollisionScene(bench), config.motion_limits(), dense=True
    )
    names = pool.joint_names.tolist()
    failures = []
    for r in rows:
        q = planning.configuration(dict(zip(names, pool.q[r])), pool.base_pose[r])
        plan = planner.plan(str(pool.chain[r]), q)
        check = plan.check if isinstance(plan, ContactMotion) else plan
        if not check.ok:
            failures.append((int(r), f"reference certificate: {check.reason}: {check.detail}"))
    return failures


def _check_with_mujoco(
    pool: Pool, config: CandidatesConfig, bench: Bench, rep: PoolVerification
) -> None:
    mj = MujocoCheck(bench, margin_m=config.min_clearance_m)
    polygon = support_polygon(bench)
    names = pool.joint_names.tolist()
    lo, hi = np.array([mj.joint_range(n) for n in names]).T
    free = np.array([not n.startswith(("gripper_", "head_")) for n in names])
    feet = {s: bench.foot_in_world(s) for s in ("left", "right")}
    for r in range(len(pool)):
        q = pool.q[r]
        margin = float(np.min(np.minimum(q - lo, hi - q)[free]))
        rep.joint_margin_min_rad = min(rep.joint_margin_min_rad, margin)
        if margin < config.joint_margin_rad - 1e-6:
            rep.failures.append((r, f"joint {margin:.3g} rad from a limit"))
        read = mj.read(names, q, pool.base_pose[r], str(pool.chain[r]))
        err = max(float(np.abs(read.sole_in_world[s] - feet[s]).max()) for s in feet)
        rep.feet_error_max = max(rep.feet_error_max, err)
        if err > CONTACT_TOLERANCE:
            rep.failures.append((r, f"a sole is {err:.3g} off its standing placement"))
        com = float(polygon.margin_m(read.com_xy_m))
        rep.com_margin_min_m = min(rep.com_margin_min_m, com)
        if com < config.com_margin_m - _SLACK:
            rep.failures.append((r, f"CoM {com:.4f} m inside the support polygon"))
        rep.arm_torque_ratio_max = max(rep.arm_torque_ratio_max, read.arm_torque_ratio)
        if read.arm_torque_ratio > config.max_torque_ratio + _SLACK:
            rep.failures.append(
                (r, f"arm gravity torque at {100 * read.arm_torque_ratio:.1f} % of an effort limit")
            )
        rep.clearance_min_m = min(rep.clearance_min_m, read.clearance_m)
        if read.clearance_m < config.min_clearance_m - CLEARANCE_TOLERANCE_M:
            rep.failures.append(
                (
                    r,
                    f"{read.closest[0]} and {read.closest[1]} "
                    f"{1e3 * read.clearance_m:.2f} mm apart",
                )
            )
