"""What a candidate pool is asked to be: sizes, targets, margins, solver limits, seed."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from planecal.core.errors import PlanecalError
from planecal.core.settings import subset_of, within
from planecal.models import CHAIN_NAMES, TABLE_PLANE, Bench
from planecal.sim.candidates.attempt import AttemptConfig
from planecal.sim.candidates.posture_ik import PoolIKConfig
from planecal.sim.planning.motion_types import MotionLimitsConfig

PLANE_TARGET_GRID = (3, 3)
"""Default targets per further plane: a 3 x 3 grid (its key and statistics leave it out while it
is the default, so that a table-only pool keeps the key it had before planes existed)."""
IK_TORQUE_HEADROOM = 0.02
"""How much tighter [effort ratio] the IK bounds the arm torques than the check after it: IPOPT
stops within its tolerances, and the check recomputes them with Pinocchio."""


@dataclass(frozen=True)
class CandidatesConfig:
    """The ``[candidates]`` table of a scenario (defaults: the paper's sizes).

    Attributes:
        per_chain: candidates wanted per chain (the paper: 1500).
        chains: chains to generate ("left", "right").
        target_grid: (n_x, n_y) table targets per chain (the paper: 18 per chain).
        plane_target_grid: (n_x, n_y) targets on each further plane of the bench
            (`planecal.models.Bench.planes`), along its frame's x and y, inside
            ``target_margin_m`` of its edges; both chains get all of them (a target no attempt
            of a chain reaches is dropped after ``probe_attempts``, as on the table).
        target_margin_m: distance [m] kept between targets and the table's front/back edges
            (90 mm: the fingertips 55 mm from them; with the injected errors the true hand
            lands tens of mm off the plan, and 16 of 813 played contacts whose fingertips were
            planned 25-50 mm from an edge rested one on it and were declared 3-point).
        target_lateral_m: lateral range [m] of a chain's targets in the plane frame, positive
            towards the chain's own side (mirrored for the right chain); 0.51 m keeps the
            fingertips 55 mm from the 1.2 m table's side edge, as ``target_margin_m`` does.
        yaw_range_deg: allowed contact-frame yaw [deg] about the table normal; [-180, 180] is free.
        joint_margin_rad: distance [rad] kept from every joint limit.
        com_margin_m: distance [m] of the CoM projection inside the support polygon (45 mm:
            the true robot's CoM sits 10-15 mm off the plan and the servoed body sways by
            ~8 mm; at the old 30 mm 36 % of 586 played contacts broke balance, above 40 mm 2 %).
        hold_idle_arm: the other arm stays at its stance posture in every candidate
            (`PoolIKConfig.hold_idle_arm`; off: drawn and solved like the touching one).
        motion_check: certify the motion the experiment plays to each candidate
            (`planecal.sim.planning.motion`): clearances, centre of pressure, limits and torques
            along the timed path; a failure is a ``motion_*`` rejection.
        motion_cop_margin_m: distance [m] the planned centre of pressure keeps inside the
            support polygon along that motion, the contact force at the goal included.
        motion_hand_clearance_m: distance [m] both hands keep from the table in the free motion
            (the true hand is tens of mm off the nominal one).
        motion_joint_margin_rad: distance [rad] every joint keeps from its limits along it.
        min_clearance_m: smallest distance [m] between bodies, and to the table (fingertips of
            the touching hand excepted).
        max_torque_ratio: largest static gravity torque of the touching arm's joints over their
            URDF effort limits (checked after the IK; the IK itself bounds it
            ``IK_TORQUE_HEADROOM`` tighter).
        max_iterations: IPOPT iteration limit per solve.
        solve_time_budget_s: IPOPT CPU-time limit per solve [s] (`PoolIKConfig.time_budget_s`).
        max_attempts_factor: a target stops after this many times its quota of attempts.
        probe_attempts: a target whose first this-many attempts all fail is unreachable.
        seed: root seed; each attempt draws from (seed, chain, target, attempt index).
    """

    per_chain: int = field(default=1500, metadata=within(1, 10**6))
    chains: tuple[str, ...] = field(default=CHAIN_NAMES, metadata=subset_of(CHAIN_NAMES))
    target_grid: tuple[int, int] = field(default=(3, 6), metadata=within(1, 100))
    plane_target_grid: tuple[int, int] = field(default=PLANE_TARGET_GRID, metadata=within(1, 100))
    target_margin_m: float = field(default=0.09, metadata=within(0.0, 1.0))
    target_lateral_m: tuple[float, float] = field(
        default=(-0.25, 0.51), metadata={**within(-2.0, 2.0), "ordered": True}
    )
    yaw_range_deg: tuple[float, float] = field(
        default=(-180.0, 180.0), metadata={**within(-180.0, 180.0), "ordered": True}
    )
    joint_margin_rad: float = field(default=0.05, metadata=within(0.0, 0.5))
    com_margin_m: float = field(default=0.045, metadata=within(0.0, 0.2))
    hold_idle_arm: bool = True
    motion_check: bool = True
    motion_cop_margin_m: float = field(default=0.035, metadata=within(0.0, 0.2))
    motion_hand_clearance_m: float = field(default=0.07, metadata=within(0.0, 0.5))
    motion_joint_margin_rad: float = field(default=0.03, metadata=within(0.0, 0.5))
    min_clearance_m: float = field(default=0.005, metadata=within(0.0, 0.1))
    max_torque_ratio: float = field(default=0.85, metadata=within(0.05, 1.0))
    max_iterations: int = field(default=40, metadata=within(1, 100000))
    solve_time_budget_s: float = field(default=0.5, metadata=within(1e-3, 600.0))
    max_attempts_factor: float = field(default=8.0, metadata=within(1.0, 1e4))
    probe_attempts: int = field(default=24, metadata=within(1, 10**6))
    seed: int = field(default=0, metadata=within(0, 2**32 - 1))

    def attempt_settings(self) -> AttemptConfig:
        """What one attempt is held to: the IK's settings (torques ``IK_TORQUE_HEADROOM``
        tighter than the check), the clearance and torque checks and the motion limits."""
        return AttemptConfig(
            ik=PoolIKConfig(
                joint_margin_rad=self.joint_margin_rad,
                com_margin_m=self.com_margin_m,
                yaw_range_rad=tuple(np.deg2rad(self.yaw_range_deg)),
                max_iterations=self.max_iterations,
                time_budget_s=self.solve_time_budget_s,
                max_torque_ratio=self.max_torque_ratio - IK_TORQUE_HEADROOM,
                hold_idle_arm=self.hold_idle_arm,
            ),
            min_clearance_m=self.min_clearance_m,
            max_torque_ratio=self.max_torque_ratio,
            motion=self.motion_limits(),
        )

    def motion_limits(self) -> MotionLimitsConfig | None:
        """What a candidate's planned motion keeps to (None: motions are not certified)."""
        return (
            MotionLimitsConfig(
                self.min_clearance_m,
                self.motion_cop_margin_m,
                self.motion_hand_clearance_m,
                self.motion_joint_margin_rad,
            )
            if self.motion_check
            else None
        )

    def chain_targets(self, side: str, bench: Bench | None = None) -> np.ndarray:
        """(T, 2) targets [m] of one chain in the table-plane frame, a grid (x-major)."""
        table = (bench or Bench()).table
        hx = table.size_xy_m[0] / 2 - self.target_margin_m
        lo, hi = self.target_lateral_m
        if hx < 0 or max(abs(lo), abs(hi)) > table.size_xy_m[1] / 2:
            raise PlanecalError(
                f"targets do not fit the {table.size_xy_m} m table: margin "
                f"{self.target_margin_m} m, lateral range {lo}..{hi} m"
            )
        n_x, n_y = self.target_grid
        xs = np.linspace(-hx, hx, n_x) if n_x > 1 else np.zeros(1)
        ys = np.linspace(lo, hi, n_y) if n_y > 1 else np.array([0.5 * (lo + hi)])
        sign = 1.0 if side == "left" else -1.0
        return np.array([(x, sign * y) for x in xs for y in ys])

    def plane_targets(self, name: str, bench: Bench) -> np.ndarray:
        """(T, 2) targets [m] on further plane ``name`` in its plane frame, a grid (x-major)
        inside ``target_margin_m`` of its edges (the same for both chains)."""
        size = bench.plane(name).size_m
        h = [0.5 * size[0] - self.target_margin_m, 0.5 * size[1] - self.target_margin_m]
        if min(h) < 0:
            raise PlanecalError(
                f"plane {name!r} ({list(size)} m) has no room for targets inside the "
                f"{self.target_margin_m} m target margin"
            )
        axes = [
            np.linspace(-hk, hk, n) if n > 1 else np.zeros(1)
            for hk, n in zip(h, self.plane_target_grid)
        ]
        return np.array([(x, y) for x in axes[0] for y in axes[1]])

    def targets(self, side: str, bench: Bench | None = None) -> list[tuple[str, np.ndarray]]:
        """Every target of one chain as (plane name, (x, y) [m] in that plane's frame): the
        table's (`chain_targets`) first, then each further plane's (`plane_targets`)."""
        bench = bench or Bench()
        out = [(TABLE_PLANE, xy) for xy in self.chain_targets(side, bench)]
        for p in bench.planes:
            out += [(p.name, xy) for xy in self.plane_targets(p.name, bench)]
        return out

    def quotas(self, n_targets: int | None = None) -> list[int]:
        """Candidates wanted from each of a chain's ``n_targets`` targets (default: the table
        grid's; the remainder goes to the first)."""
        n_t = self.target_grid[0] * self.target_grid[1] if n_targets is None else n_targets
        base, extra = divmod(self.per_chain, n_t)
        return [base + (1 if t < extra else 0) for t in range(n_t)]

    def max_attempts(self, quota: int) -> int:
        """Attempts a target of ``quota`` candidates may use: ``max_attempts_factor`` x the quota,
        at least the probe."""
        return max(self.probe_attempts, math.ceil(self.max_attempts_factor * quota))

    def to_json_dict(self) -> dict:
        """The fields, tuples as lists (what the pool key hashes and the pool statistics hold)."""
        d = asdict(self)
        d["chains"], d["target_grid"] = list(self.chains), list(self.target_grid)
        if tuple(self.plane_target_grid) == PLANE_TARGET_GRID:
            del d["plane_target_grid"]  # a table-only pool's key and statistics as before
        else:
            d["plane_target_grid"] = list(self.plane_target_grid)
        d["target_lateral_m"], d["yaw_range_deg"] = (
            list(self.target_lateral_m),
            list(self.yaw_range_deg),
        )
        return d
