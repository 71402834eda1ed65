"""Whole-body quasi-static contact IK of one chain: an IPOPT problem built once, solved per draw.

Decision variables: the ``base_link`` pose (free-flyer: position [m] and a rotation vector [rad]
about the half-sitting orientation) and the body joints (grippers and head held at 0).
Constraints:

- both soles at their bench standing placements (6 + 6 equations);
- the contact frame on the contact plane at the target: height 0, contact z along the plane
  normal (2 equations), in-plane position = target (2); yaw about the normal free or ranged. The
  plane is the table or a further plane of the bench (`planecal.models.Bench.planes`: a wall, a
  tilted panel), its nominal frame a constant of the problem (one solver per chain and plane);
- quasi-static balance: the CoM's ground projection inside the feet's support polygon by a margin.
  Assumption on the hand force: none. The hand first reaches its approach pose just above the
  table in position control, without contact, so the posture must balance on the feet alone; the
  admittance push that follows (tens of newtons against the model's 885 N weight) moves the feet's
  centre of pressure by about F d / (M g) (~1.1 cm for 20 N at 0.5 m), which the margin covers;
- the torso's and the touching arm's static gravity torques within ``max_torque_ratio`` of their
  URDF effort limits (9 two-sided rows; gravity in ``base_link`` follows the base orientation):
  the simulated controller refuses arm postures beyond the limits, and as a check after the IK
  the bound rejected the far targets' postures often enough to leave them short of their quota;
  a torso beyond its limit sags under MuJoCo's clamped servo and drops the hand onto the table
  (all 13 contacts of 110 that hit the table at over 100 N in a quick campaign needed 101-125 %
  of the torso's effort at their transfer or goal posture);
- joint limits shrunk by a margin (variable bounds).

Cost: squared distance of the joints to a uniform random in-limit draw, which is also the initial
guess of the joints (the paper's posture sampling); the base starts between the two poses that
the drawn legs give it from each standing foot. Plus soft self-collision terms
(`planecal.sim.candidates.soft_terms`): thighs kept apart, shoulders kept off their limits. The
target and the draw are solver parameters, so the solver is built once and reused; IPOPT's
iteration and CPU-time limits bound every solve (two phases, see `PostureIK.solve`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import casadi as ca
import numpy as np
import pinocchio as pin

from planecal.core.errors import PlanecalError
from planecal.core.paths import cache_root
from planecal.models import TABLE_PLANE, Bench, get_chain, idle_arm_posture, load_pinocchio_model
from planecal.models.chains import TORSO_JOINTS, other_side
from planecal.models.lie import ca_so3_exp
from planecal.models.statics import arm_joint_names
from planecal.sim.candidates.ik_config import PoolIKConfig
from planecal.sim.candidates.jit import compiled_nlpsol
from planecal.sim.candidates.soft_terms import shoulder_penalty, thigh_penalty
from planecal.sim.planning.support import support_polygon
from planecal.sim.planning.wholebody import WholeBodyKinematics, full_configuration

FIXED_JOINT_PREFIXES = ("gripper_", "head_")
"""Joints held at 0: the grippers (the bench gripper is rigid) and the head (plays no part).
The other arm is held too, at its idle posture (`PoolIKConfig.hold_idle_arm`)."""
FEET = {"left": "left_sole_link", "right": "right_sole_link"}
REVERSED_STATUS = "Contact_Normal_Reversed"
"""Status of a solve stopped after its first phase with the hand upside down."""


@dataclass(frozen=True)
class PostureSolution:
    """One IPOPT solve of the contact IK (not the differential IK's `planecal.sim.IKSolution`).

    ``q`` holds every revolute joint in Pinocchio order [rad]."""

    status: str
    """IPOPT's return status."""
    q: np.ndarray
    base_pose: np.ndarray
    """base_link in the world: xyz [m] + quaternion xyzw."""
    residual: float
    """Largest violation [m or rad] of the equality constraints and of the contact frame's
    orientation rows (its z away from the table, its yaw range): an iteration-limited solve can
    meet the equalities with the hand upside down (z into the table), a local minimum of the
    infeasibility that nothing after the IK checked as such."""
    com_margin_m: float
    """CoM projection's distance inside the full support polygon [m]."""
    yaw_rad: float
    iterations: int
    solve_s: float
    torque_ratio: float = float("nan")
    """The touching arm's largest gravity torque over its effort limit (the IK's own model)."""


class PostureIK:
    """The contact IK of one chain on a bench (see the module docstring).

    Args:
        side: chain whose hand touches the plane ("left" or "right").
        bench: feet, table, further planes and gripper (default: the default bench).
        settings: margins, yaw range and solver limits.
        model: fixed-base Pinocchio model holding the nominal robot.
        plane: the contact plane, "table" or one of ``bench.planes``.
    """

    def __init__(
        self,
        side: str,
        bench: Bench | None = None,
        settings: PoolIKConfig | None = None,
        model: pin.Model | None = None,
        plane: str = TABLE_PLANE,
    ):
        self.chain = get_chain(side)
        self.bench = bench or Bench()
        self.plane = plane
        self._T_world_plane = self.bench.plane_in_world(plane)
        self.settings = settings or PoolIKConfig()
        self.kin = WholeBodyKinematics(model if model is not None else load_pinocchio_model())
        self.polygon = support_polygon(self.bench)
        self.support = self.polygon.simplified()  # the constraint: fewer edges, a bit inside
        names = self.kin.joint_names
        held = idle_arm_posture(other_side(side)) if self.settings.hold_idle_arm else {}
        self.free = np.array(
            [
                i
                for i, n in enumerate(names)
                if not n.startswith(FIXED_JOINT_PREFIXES) and n not in held
            ]
        )
        self.fixed_q = np.array([held.get(n, 0.0) for n in names])
        m, margin = self.kin.model, self.settings.joint_margin_rad
        self.lower = m.lowerPositionLimit[self.free] + margin
        self.upper = m.upperPositionLimit[self.free] - margin
        if np.any(self.lower >= self.upper):
            bad = names[int(self.free[np.argmax(self.lower >= self.upper)])]
            raise PlanecalError(f"joint margin {margin} rad leaves no range for {bad}")
        self._build()

    @property
    def free_joint_names(self) -> tuple[str, ...]:
        """Names of the joints the IK solves for, in the order of its variables."""
        return tuple(self.kin.joint_names[i] for i in self.free)

    def random_draw(self, rng: np.random.Generator) -> np.ndarray:
        """Uniform draw of the free joints [rad] inside the margin-shrunk limits."""
        return rng.uniform(self.lower, self.upper)

    def _build(self) -> None:
        n, ch, s = len(self.free), self.chain, self.settings
        x = ca.SX.sym("x", 6 + n)
        target, q_ref = ca.SX.sym("target_xy", 2), ca.SX.sym("q_ref", n)
        R_wb, p_wb = ca_so3_exp(x[3:6]), x[0:3]
        q = full_configuration(self.kin.nq, self.free, x[6:], self.fixed_q)
        joints = self.kin.joint_placements(q)
        frames = self.kin.frame_placements(q, [*FEET.values(), ch.tool_frame], joints)
        g_eq = []
        for side, frame in FEET.items():
            R, p = frames[frame]
            F = self.bench.foot_in_world(side)
            g_eq += [
                p_wb + R_wb @ p - ca.DM(F[:3, 3]),
                _rotation_error(ca.DM(F[:3, :3]).T @ R_wb @ R),
            ]
        R_pc, p_pc = self._contact_in_plane(R_wb, p_wb, *frames[ch.tool_frame])
        g_eq += [p_pc[2], R_pc[0, 2], R_pc[1, 2], p_pc[0:2] - target]
        com_xy = (p_wb + R_wb @ self.kin.com(q, joints))[0:2]
        sp = self.support
        g_com = ca.DM(sp.normals) @ com_xy - ca.DM(sp.offsets) + s.com_margin_m
        g_in = [g_com, -R_pc[2, 2]]
        if not s.yaw_is_free:
            c, h = 0.5 * (s.yaw_range_rad[0] + s.yaw_range_rad[1]), 0.5 * np.ptp(s.yaw_range_rad)
            g_in.append(np.cos(h) - (R_pc[0, 0] * np.cos(c) + R_pc[1, 0] * np.sin(c)))
        arm = (*TORSO_JOINTS, *arm_joint_names(ch.side)) if np.isfinite(s.max_torque_ratio) else ()
        g_base = R_wb.T @ ca.DM(self.kin.model.gravity.linear)
        g_tau = (
            self.kin.gravity_torque(q, arm, g_base, joints) / ca.DM(self.kin.effort_limits(arm))
            if arm
            else ca.SX(0, 1)
        )
        g_eq, g_in = ca.vertcat(*g_eq), ca.vertcat(*g_in)
        self._n_eq, n_in = g_eq.shape[0], g_in.shape[0]
        # the contact frame's orientation rows: -R_pc[2, 2] (its z against the normal) first
        self._contact_rows = slice(self._n_eq + g_com.shape[0], self._n_eq + n_in)
        cost = ca.sumsqr(x[6:] - q_ref)
        if s.thigh_weight > 0:
            cost = cost + s.thigh_weight * thigh_penalty(self.kin, q, joints, s.thigh_gap_m)
        if s.shoulder_weight > 0:
            cost = cost + s.shoulder_weight * self._shoulder_penalty(x[6:])
        nlp = {
            "x": x,
            "p": ca.vertcat(target, q_ref),
            "f": cost,
            "g": ca.vertcat(g_eq, g_in, g_tau),
        }

        def phase_solver(options: dict) -> ca.Function:
            return compiled_nlpsol(
                f"contact_ik_{ch.side}" + ("" if self.plane == TABLE_PLANE else f"_{self.plane}"),
                nlp,
                {"print_time": False, "error_on_fail": False, **options},
                cache_root() / "jit",
            )

        first, finish = self._phase_options()
        self.solver = phase_solver(first)
        self._finish = None if finish is None else phase_solver(finish)
        self._outputs = ca.Function(
            "outputs",
            [x],
            [com_xy, ca.atan2(R_pc[1, 0], R_pc[0, 0]), ca.mmax(ca.fabs(g_tau)) if arm else np.nan],
        )
        r = np.full(len(arm), s.max_torque_ratio)
        self._bounds = {
            "lbx": np.r_[np.full(6, -np.inf), self.lower],
            "ubx": np.r_[np.full(6, np.inf), self.upper],
            "lbg": np.r_[np.zeros(self._n_eq), np.full(n_in, -np.inf), -r],
            "ubg": np.r_[np.zeros(self._n_eq + n_in), r],
        }
        qs = ca.SX.sym("q_free", n)
        soles = self.kin.frame_placements(
            full_configuration(self.kin.nq, self.free, qs, self.fixed_q), list(FEET.values())
        )
        self._soles = ca.Function("soles", [qs], [v for f in FEET.values() for v in soles[f]])

    def _phase_options(self) -> tuple[dict, dict | None]:
        """IPOPT options of the two phases (each half the time budget; one phase: its options
        and None)."""
        s = self.settings
        if not s.two_phase:
            return s.ipopt_options(), None
        half = 0.5 * s.time_budget_s
        return (
            s.ipopt_options(s.check_iteration, half),
            s.ipopt_options(s.max_iterations - s.check_iteration, half),
        )

    def _shoulder_penalty(self, q_free):
        m = self.settings.joint_margin_rad
        return shoulder_penalty(
            q_free,
            self.free_joint_names,
            self.lower - m,
            self.upper + m,
            self.settings.shoulder_keep_rad,
        )

    def _contact_in_plane(self, R_wb, p_wb, R_bt, p_bt):
        """(R, p) of the contact frame in the contact plane's frame."""
        T_tc = self.bench.contact_in_tool(self.chain.side)
        R_wc = R_wb @ R_bt @ ca.DM(T_tc[:3, :3])
        p_wc = p_wb + R_wb @ (p_bt + R_bt @ ca.DM(T_tc[:3, 3]))
        P = self._T_world_plane
        return ca.DM(P[:3, :3]).T @ R_wc, ca.DM(P[:3, :3]).T @ (p_wc - ca.DM(P[:3, 3]))

    def initial_base(self, q_ref: np.ndarray) -> np.ndarray:
        """Base position [m] and rotation vector [rad] halfway between the two poses that the
        drawn legs give it from each standing foot (fewer iterations and failures than starting
        from half-sitting or from one foot, measured)."""
        Rl, pl, Rr, pr = (np.asarray(v) for v in self._soles(q_ref))
        poses = []
        for side, R, p in (("left", Rl, pl.ravel()), ("right", Rr, pr.ravel())):
            F = self.bench.foot_in_world(side)
            R_wb = F[:3, :3] @ R.T
            poses.append(np.r_[F[:3, 3] - R_wb @ p, pin.log3(R_wb)])
        return 0.5 * (poses[0] + poses[1])

    def solve(self, target_xy: np.ndarray, q_ref: np.ndarray) -> PostureSolution:
        """Posture touching the plane at ``target_xy`` [m] (plane frame), near draw ``q_ref``.

        Two phases: ``check_iteration`` IPOPT iterations from the draw; an unfinished solve
        whose hand is still upside down (contact z into the table) is stopped there, as
        it hardly ever recovers (a local minimum of the infeasibility: 1 of the 2 causes of
        the iteration limit, measured); any other restarts IPOPT from where it stands (fresh
        barrier) for the remaining iterations. Measured on 720 paper attempts against one
        40-iteration phase: the same acceptance (58 %), 15 % fewer IPOPT iterations per
        accepted candidate (41 vs 49).
        """
        t0 = time.perf_counter()
        x0 = np.r_[self.initial_base(q_ref), q_ref]
        p = np.r_[target_xy, q_ref]
        sol = self.solver(x0=x0, p=p, **self._bounds)
        stats = self.solver.stats()
        status, iterations = str(stats["return_status"]), int(stats["iter_count"])
        if self._finish is not None and status == "Maximum_Iterations_Exceeded":
            if -float(sol["g"][self._contact_rows.start]) < self.settings.reversed_normal_cos:
                status = REVERSED_STATUS
            else:
                sol = self._finish(x0=sol["x"], p=p, **self._bounds)
                stats = self._finish.stats()
                status = str(stats["return_status"])
                iterations += int(stats["iter_count"])
        solve_s = time.perf_counter() - t0
        x = np.asarray(sol["x"]).ravel()
        g = np.asarray(sol["g"]).ravel()
        com_xy, yaw, torque = (np.asarray(v).ravel() for v in self._outputs(x))
        q = self.fixed_q.copy()
        q[self.free] = x[6:]
        quat = pin.Quaternion(pin.exp3(x[3:6])).coeffs()  # xyzw
        return PostureSolution(
            status=status,
            q=q,
            base_pose=np.r_[x[0:3], quat],
            residual=float(max(np.abs(g[: self._n_eq]).max(), g[self._contact_rows].max())),
            com_margin_m=float(self.polygon.margin_m(com_xy)),
            yaw_rad=float(yaw[0]),
            iterations=iterations,
            solve_s=solve_s,
            torque_ratio=float(torque[0]),
        )


def _rotation_error(E):
    """Vee of the skew part of E (sin(angle) * axis): zero and full rank at E = I."""
    return 0.5 * ca.vertcat(E[2, 1] - E[1, 2], E[0, 2] - E[2, 0], E[1, 0] - E[0, 1])
