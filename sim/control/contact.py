"""The paper's contact state machine, played on the simulated robot.

free motion (position control, to an approach pose above the goal, planned with the planning
model) -> go-to-contact (guarded descent along the normal at bounded speed; contact when the
force exceeds a threshold for N_f samples) -> 3-point alignment (admittance on the normal
force and the wrist moments until the moments stay under a tolerance for N_a samples) ->
record (encoders and F/T averaged over a settled window; if the contact did not stay within
the tolerances the alignment resumes) -> release (lift until contact-free for N_a samples).
Cartesian admittance references reach the joints through the whole-body IK.
"""

from __future__ import annotations

import contextlib
import time

import mujoco
import numpy as np
import pinocchio as pin

from planecal.models import get_chain
from planecal.sim.control.contact_result import PHASES, ContactResult, GroundTruth
from planecal.sim.control.free_motion import FreeMotionEpisode
from planecal.sim.control.monitor import Abort
from planecal.sim.planning.motion_types import ContactMotion
from planecal.sim.planning.support import polygon_margin_m
from planecal.sim.vec import cross3, norm
from planecal.sim.world.ground_truth import contact_z_roll_pitch, table_contacts

POSTURE_RATE = 3.0
"""Rate [1/s] at which the posture pull of the contact phases closes the gap to the goal."""
POSTURE_RAMP_S = 1.0
"""Time [s] over which that rate grows from 0 (smoothstep) once the contact phases begin. At
full rate from the first tick the body leapt from the transfer posture towards the goal's, and
the feet's centre of pressure swung by 4 cm within 0.3 s while the CoM hardly moved: replayed
on the true robots of five campaigns, 25 of 33 balance failures happened so, in the descent;
with a 1 s ramp 23 of the 33 played (0.5 s: 17), and the replayed successes all still did."""
PULL_CLOSED = 3.0
"""The hand waits above the goal until the ramped pull has closed all but exp(-PULL_CLOSED) of
the body's gap to the goal posture, then descends: the body moves while the hand is free, not
while it is blocked on the table (pulled during the contact, the body's motion, null for the
nominal model but not for the true one, doubled the recorded contacts' tilt and made one
2-point contact pass for 3-point in `default` seeds 0-4)."""
BOOST_PER_TICK = 1.03
"""Growth of the fine rotational gain per control tick while the hand pivots unnoticed."""
MAX_BOOST = 20.0
"""Largest boost of the fine gain."""
CONTACT_POSTURE_WEIGHT = 0.1
"""Posture pull [1/rad] of the contact phases (above the leg damping: the legs follow too)."""


def _clip_to_disc(p: np.ndarray, radius: float) -> np.ndarray:
    """``p`` moved radially into the disc of ``radius`` (where a centre of pressure can be)."""
    r = float(norm(p))
    return p * (radius / r) if r > radius else p


class ContactEpisode(FreeMotionEpisode):
    """One contact of one hand; `run` plays it to a `ContactResult`.

    Args:
        robot: the simulated robot (its reference is where the episode starts).
        side: the hand.
        options: the state machine's knobs.
    """

    # the state of the alignment, reset at its start (`align`)
    _boost: float
    """Multiplier of the fine rotational gain (`_update_boost`)."""
    _last_moment: np.ndarray | None
    """(2,) moment [N m] of the last tick (None: none yet)."""
    _pivot_speed: float
    """Pivoting speed [rad/s] (`_update_pivot`)."""
    _last_pivot: np.ndarray | None
    """(2,) direction of the last pivot (None: none yet)."""

    # ---- contact phases ------------------------------------------------------------------

    def contact_step(self, twist_local: np.ndarray) -> np.ndarray:
        """`twist_step` of the contact phases: the hand follows ``twist_local`` exactly and the
        rest of the body is pulled towards the goal posture in its null space (without the
        pull the body drifts through the redundancy, and the recorded posture is not the one
        the selection chose)."""
        rb = self.robot
        s = min(1.0, (self.scene.data.time - self._pull_t0) / POSTURE_RAMP_S)
        rate = POSTURE_RATE * s * s * (3.0 - 2.0 * s)
        q_pull = pin.interpolate(
            rb.planning.model, rb.q_ref, self._q_goal, min(1.0, rate * self.dt)
        )
        return self.twist_step(twist_local, q_posture=q_pull, posture_weight=CONTACT_POSTURE_WEIGHT)

    def pull_closed(self) -> bool:
        """Whether the posture pull has closed all but exp(-`PULL_CLOSED`) of the gap it had
        when it began: its rate integrated since, POSTURE_RATE * (t - ramp / 2) once the
        smoothstep ramp is over."""
        t = self.scene.data.time - self._pull_t0
        if t < POSTURE_RAMP_S:
            return False
        return POSTURE_RATE * (t - 0.5 * POSTURE_RAMP_S) >= PULL_CLOSED

    def descend(self, p_goal: np.ndarray, fast: bool = True) -> None:
        """Guarded descent along the contact normal: fast down to the approach height, then
        at the go-to-contact speed, and at ``contact_speed_m_s`` over the last
        ``contact_zone_m`` above the planned contact, until the normal force (the table pushes
        the hand up) exceeds the threshold for N_f samples. The speed changes at a bounded
        acceleration (a jerk would read as a contact force). While the hand is clearly free
        the F/T estimate keeps re-taring slowly (``running_tare_s``), so that the contact is
        felt, and its moments computed, against a fresh zero."""
        o = self.o
        count, speed = 0, 0.0
        dv = o.max_acceleration_m_s2 * self.dt
        rate = min(1.0, self.dt / o.running_tare_s)
        while count < o.n_force_samples:
            h = self.height_above(p_goal)
            target = (
                o.lift_speed_m_s
                if fast and h > o.approach_height_m
                else o.descent_speed_m_s
                if h > o.contact_zone_m
                else min(o.descent_speed_m_s, o.contact_speed_m_s)
            )
            speed = float(np.clip(target, speed - dv, speed + dv))
            self.tick(self.contact_step(np.array([0, 0, -speed, 0, 0, 0])))
            count = count + 1 if self.wrench[2] > o.contact_force_n else 0  # table pushes up
            if count == 0 and abs(self.wrench_now[2]) < 0.25 * o.contact_force_n:
                self.estimator.track_bias(self.raw, rate)
            if h < -o.max_overtravel_m:
                raise Abort(
                    "never_touched",
                    f"{-1e3 * h:.0f} mm past the planned contact without feeling the table",
                )

    def alignment_twist(self) -> np.ndarray:
        """Admittance of the 3-point phase: (v, omega) [m/s, rad/s] in the contact frame.

        Normal: v_n = k_f (f_n - f_target). Rotation, from the centre of pressure (COP,
        moment / normal force) against the fingertip triangle: on or outside its edges one
        or two fingertips carry the load and the hand pivots freely, so it turns at a bounded
        speed about the COP (the loaded fingertips stay put, the others come down); inside
        it, all three touch and the hand is stiff in rotation, so it turns at a low gain
        times the moment, and not at all under half the moment tolerance. The nominal
        geometry can put the estimated COP a centimetre off: a moment that keeps its
        direction without decreasing (the hand is in fact pivoting) boosts that gain until it
        changes side. Tangential force and torsion are yielded to as well, so that friction
        stores no load.
        """
        o = self.o
        f_n, m_xy = self.wrench[2], self.wrench[3:5]
        v = np.zeros(3)
        v[2] = np.clip(
            o.force_gain_m_per_ns * (f_n - o.target_force_n),
            -o.max_normal_speed_m_s,
            o.max_normal_speed_m_s,
        )
        v[:2] = np.clip(
            o.tangential_gain_m_per_ns * self.wrench[:2],
            -o.max_normal_speed_m_s,
            o.max_normal_speed_m_s,
        )
        w = np.zeros(3)
        w[2] = np.clip(
            o.torsion_gain_rad_per_nms * self.wrench[5],
            -o.max_angular_speed_rad_s,
            o.max_angular_speed_rad_s,
        )
        m = float(norm(m_xy))
        if f_n > o.contact_force_n and m > 0.5 * o.moment_tolerance_nm:
            cop = np.array([-m_xy[1], m_xy[0]]) / f_n
            if (
                polygon_margin_m(self._triangle, cop, self._triangle_normals) > o.inside_margin_m
            ):  # three touch
                self._update_boost(m_xy, m)
                w[:2] = np.clip(
                    self._boost * o.moment_gain_rad_per_nms * m_xy,
                    -o.max_angular_speed_rad_s,
                    o.max_angular_speed_rad_s,
                )
            else:  # pivot about the loaded fingertip(s)
                self._update_pivot(m_xy / m)
                w[:2] = self._pivot_speed * m_xy / m
                p = np.append(_clip_to_disc(cop, self._rho), 0.0)
                v += cross3(p, w)
        return np.concatenate((v, w))

    def _update_boost(self, m_xy: np.ndarray, m: float) -> None:
        """Grow the fine gain while the moment keeps its direction and does not shrink (a
        pivoting hand), drop it back when the moment swings to the other side."""
        d = m_xy / m
        last = self._last_moment
        if last is not None:
            same_side = d @ (last / norm(last)) > 0.9
            if not same_side:
                self._boost = 1.0
            elif m > 0.99 * norm(last):
                self._boost = min(self._boost * BOOST_PER_TICK, MAX_BOOST)
        self._last_moment = m_xy.copy()

    def _update_pivot(self, d: np.ndarray) -> None:
        """Slow the pivoting down (``pivot_slowdown``) when its direction ``d`` turns against the
        last one: the hand overshot the 3-point pose and rocks onto the other fingertips."""
        last = self._last_pivot
        if last is not None and d @ last < 0:
            self._pivot_speed = max(
                self.o.pivot_slowdown * self._pivot_speed,
                self.o.min_pivot_fraction * self.o.max_angular_speed_rad_s,
            )
        self._last_pivot = d

    def align(self, p_goal: np.ndarray) -> None:
        """3-point admittance until the moments stay under the tolerance for N_a samples; a
        lost contact (no force for N_f samples) goes back to the guarded descent. The timeout
        counts all the alignment time of the contact (``_align_t``)."""
        o = self.o
        count, lost = 0, 0
        self._boost, self._last_moment = 1.0, None
        self._pivot_speed, self._last_pivot = o.max_angular_speed_rad_s, None
        while count < o.n_aligned_samples:
            self.tick(self.contact_step(self.alignment_twist()))
            self._align_t += self.dt
            t = self._align_t
            ok = (
                norm(self.wrench[3:5]) < o.moment_tolerance_nm
                and abs(self.wrench[2] - o.target_force_n) < o.force_tolerance_n
            )
            count = count + 1 if ok else 0
            lost = lost + 1 if self.wrench_now[2] < 0.5 * o.contact_force_n else 0
            if lost >= o.n_force_samples:
                self.descend(p_goal, fast=False)
                lost = 0
            if t > o.align_timeout_s:
                raise Abort(
                    "no_three_point_contact",
                    f"moments {np.round(self.wrench[3:5], 3)} N m after {t:.1f} s",
                )

    def record(self):
        """Keep the 3-point admittance on (the contact stays regulated, the hand does not
        move: it is blocked on three points), let it settle, average encoders and F/T over
        the window; snapshot the truth.

        Returns (encoders, wrench, truth, ankle wrenches per side), or None when the contact did
        not stay static over the window (mean moment or normal force off their tolerances): the
        alignment then resumes.
        """
        o = self.o
        n_settle = int(round(o.record_settle_s / self.dt))
        n_window = max(1, int(round(o.record_window_s / self.dt)))
        enc, wr, ankle = [], [], []
        for k in range(n_settle + n_window):
            self.tick(self.contact_step(self.alignment_twist()))
            if k >= n_settle:
                enc.append(self.encoders)
                wr.append(self.wrench_now)
                ankle.append(self.robot.ankle_wrenches())
        w = np.mean(wr, axis=0)
        if (
            norm(w[3:5]) > o.moment_tolerance_nm
            or abs(w[2] - o.target_force_n) > o.force_tolerance_n
        ):
            return None
        mujoco.mj_forward(self.scene.model, self.scene.data)
        c = table_contacts(self.scene, self.side, self.plane)
        z, roll, pitch = contact_z_roll_pitch(self.scene, self.side, self.plane)
        m = self.monitor
        truth = GroundTruth(
            c.on_top,
            c.penetration_m,
            c.normal_force_n,
            float(z),
            float(roll),
            float(pitch),
            m.peak_force_n,
            *m.max_weld,
            m.min_balance_m,
        )
        return np.mean(enc, axis=0), w, truth, self.robot.mean_ankle_wrenches(ankle)

    def release(self) -> None:
        """Lift along the normal until contact-free for N_a samples: the force is under the
        release threshold, or no longer changes while the hand moves (a residual bias of the
        estimate is not a contact); in any case once lifted by the release clearance (the
        table is where the contact was)."""
        o = self.o
        lifted, count = 0.0, 0
        last = self.wrench_now[:3].copy()
        while count < o.n_aligned_samples and lifted < o.release_clearance_m:
            self.tick(self.contact_step(np.array([0, 0, o.release_speed_m_s, 0, 0, 0])))
            lifted += o.release_speed_m_s * self.dt
            f = self.wrench_now[:3]
            free = (
                norm(f) < o.release_force_n
                or norm(f - last) < o.steady_force_n / o.n_aligned_samples
            )
            last = f.copy()
            count = count + 1 if free and lifted >= o.release_height_m else 0

    # ---- whole episode -------------------------------------------------------------------

    def run(self, motion: ContactMotion) -> ContactResult:
        """Play the phases from the robot's current reference: the planned free motion
        (`planecal.sim.planning.motion`: its waypoints, in its durations) to the transfer
        posture above the goal, then the contact at ``motion.q_goal``."""
        wall = time.perf_counter()
        self._limit_ticks = 0
        self._q_goal = q_goal = motion.q_goal
        recorded = (None, None, None, None)
        p_goal = self.robot.planning.contact_pose(q_goal, self.side)[:3, 3]
        bounds = contextlib.ExitStack()
        try:
            self.phase = PHASES.index("free")
            for q_via, duration in zip(motion.waypoints, motion.durations_s):
                self.joint_move(q_via, duration)
            # the contact phases start where the certified motion ended, which may lie outside
            # the IK's comfort bounds: admitted, or the first steps pull the body back in at
            # full speed (a 3 mm per tick base jump threw the centre of pressure out of the feet)
            bounds.enter_context(self.ik.admitting(self.robot.q_ref))
            self.settle_and_tare()
            self._pull_t0 = self.scene.data.time  # the posture pull ramps in from here
            while not self.pull_closed():  # the body reaches the goal posture, the hand still
                self.tick(self.contact_step(np.zeros(6)))
            self.phase = PHASES.index("descend")
            self.descend(p_goal)
            self._align_t = 0.0
            while True:  # the alignment resumes when the recorded contact was not static
                self.phase = PHASES.index("align")
                self.align(p_goal)
                self.phase = PHASES.index("record")
                recorded = self.record()
                if recorded is not None:
                    break
                recorded = (None, None, None, None)
            self.phase = PHASES.index("release")
            self.release()
            self.monitor.check_warnings()
            reason, detail = "ok", "3-point contact recorded"
        except Abort as a:
            reason, detail = a.reason, a.detail
        except np.linalg.LinAlgError as e:  # a singular IK system: the state is unusable
            reason, detail = "unstable", f"linear algebra failed in the controller: {e}"
        finally:
            bounds.close()
        return self._result(reason, detail, *recorded, time.perf_counter() - wall)

    def _result(self, reason, detail, enc, wrench, truth, ankle, wall_s) -> ContactResult:
        names = self.scene.joint_names
        q15 = joints = None
        if enc is not None:
            joints = dict(zip(names, map(float, enc)))
            q15 = np.array([joints[j] for j in get_chain(self.side).joints])
        return ContactResult(
            reason == "ok",
            reason,
            detail,
            self.side,
            q15,
            joints,
            wrench,
            truth,
            float(self.scene.data.time - self.t0),
            wall_s,
            self.series.frozen(),
            ankle,
            self.plane,
        )
