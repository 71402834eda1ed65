"""The simulated robot as its controller sees it: servos, encoders, F/T sensors, one model.

`SimRobot` joins the physical scene (the truth, hidden) with the controller's side: a planning
model (nominal unless told otherwise), its whole-body IK, the joint servos, and the last
commanded reference configuration, so that consecutive motions start where the last one ended.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin

from planecal.core.errors import PlanecalError
from planecal.models import get_chain
from planecal.sim.planning.planning_model import PlanningModel
from planecal.sim.planning.stance import standing_configuration
from planecal.sim.planning.types import WholeBodyIKConfig
from planecal.sim.planning.whole_body_ik import WholeBodyIK
from planecal.sim.robot.servo import JointServo
from planecal.sim.world.scene import Scene
from planecal.sim.world.truth import pose_to_matrix

CLOSURE_RATE = 0.05
"""Low-pass fraction per control tick of the right-sole target taken from the encoders."""


class SimRobot:
    """Controller-side access to a scene.

    Args:
        scene: the true robot and its world.
        planning: the controller's model (default: nominal TALOS on the scene's bench).
        ik_options: weights and limits of the whole-body IK.
        level_base: take the left sole's tilt in the planning model from the base IMU
            (`track_closure`), so that the planned CoM is the true one (off: the nominal
            flat sole, and a true CoM centimetres off the planned one).
    """

    def __init__(
        self,
        scene: Scene,
        planning: PlanningModel | None = None,
        ik_options: WholeBodyIKConfig | None = None,
        level_base: bool = True,
    ):
        self.scene = scene
        self.planning = planning or PlanningModel(bench=scene.bench)
        self.ik = WholeBodyIK(self.planning, ik_options)
        self.servo = JointServo(scene, self.ik)
        self._q_ref: np.ndarray | None = None
        self.level_base = level_base
        self._support: np.ndarray | None = None
        self._soles = [self.planning.frame_id(get_chain(s).foot_frame) for s in ("left", "right")]
        self._closure_data = self.planning.model.createData()
        self._closure_q = self.planning.configuration({}, np.array([0, 0, 0, 0, 0, 0, 1.0]))
        self._enc_iq = np.array([self.planning.idx_q(n) for n in scene.joint_names])
        self._T_left_standing = pin.SE3(scene.bench.foot_in_world("left"))  # read-only use
        self._base_body = scene.model.body("base_link").id
        # taken now, from the initial state: computed through the scene's state of the moment,
        # its last bits would depend on what the robot did first (so on how contacts are spread
        # over worker processes)
        self.support_polygon()

    def support_polygon(self) -> np.ndarray:
        """(k, 2) support polygon of the standing feet in the world [m] (cached)."""
        if self._support is None:
            from planecal.sim.world.geometry import support_polygon

            self._support = support_polygon(self.scene)
        return self._support

    @property
    def q_ref(self) -> np.ndarray:
        """The last commanded planning configuration (nq,), where the next motion starts
        (`PlanecalError` before the robot stood or was placed: see `has_reference`)."""
        if self._q_ref is None:
            raise PlanecalError("the robot has no reference yet: stand() or place() it first")
        return self._q_ref

    @q_ref.setter
    def q_ref(self, q: np.ndarray) -> None:
        self._q_ref = q

    @property
    def has_reference(self) -> bool:
        """Whether a reference was commanded (`stand`, `place` or `command`)."""
        return self._q_ref is not None

    @property
    def time_s(self) -> float:
        """Simulated time [s]."""
        return float(self.scene.data.time)

    def command(self, q_ref: np.ndarray) -> None:
        """Servo the joints to the planning configuration ``q_ref`` (kept as the reference)."""
        self.q_ref = q_ref.copy()
        self.servo.command(q_ref)

    def step(self, n: int = 1) -> None:
        """Advance the simulation ``n`` MuJoCo steps."""
        mujoco.mj_step(self.scene.model, self.scene.data, nstep=n)

    def physics_rate(self, steps: int = 2000, repeats: int = 3) -> float:
        """MuJoCo steps per CPU second of this scene from its current state (the best of
        ``repeats`` runs of ``steps`` steps, on a copy: the robot's own state is untouched).
        Taken while the robot stands, it is the limit of any controller on this scene: a
        played second costs at least 1 / (rate * timestep) CPU seconds."""
        import time

        m = self.scene.model
        best = 0.0
        for _ in range(repeats):
            d = mujoco.MjData(m)
            mujoco.mj_copyData(d, m, self.scene.data)
            t = time.process_time()
            mujoco.mj_step(m, d, nstep=steps)
            best = max(best, steps / max(time.process_time() - t, 1e-9))
        return best

    def encoders(self) -> np.ndarray:
        """One sample of the 32 joint encoders [rad] (scene order): the cyclic error, noise,
        then quantisation."""
        sc = self.scene
        q = sc.data.sensordata[sc.enc_adr].copy()
        o = sc.options.encoders
        if o.cyclic_amplitude_rad > 0:
            q += o.cyclic_amplitude_rad * np.sin(q + np.asarray(o.cyclic_phase_rad))
        if o.sigma_rad > 0:
            q += sc.rng.normal(0.0, o.sigma_rad, size=q.shape)
        if o.resolution_rad > 0:
            q = np.round(q / o.resolution_rad) * o.resolution_rad
        return q

    def wrench(self, side: str) -> np.ndarray:
        """Raw wrist F/T reading (force [N], torque [N m]) in the F/T frame: the wrench of the
        arm on the hand (so it includes the hand's weight)."""
        return np.concatenate(
            (self.scene.sensor(f"{side}_ft_force"), self.scene.sensor(f"{side}_ft_torque"))
        )

    def ankle_wrench(self, side: str) -> np.ndarray:
        """One sample of the ankle F/T sensor of ``side`` with its noise, as the elastic
        calibration model takes it (`planecal.calib.model.elastic`): the wrench that the sole
        applies to the leg, force [N] then moment [N m] about the sole origin, sole frame (the
        opposite of the raw reading, the leg's wrench on the sole)."""
        sc = self.scene
        w = -np.concatenate(
            (sc.sensor(f"{side}_ankle_ft_force"), sc.sensor(f"{side}_ankle_ft_torque"))
        )
        o = sc.options.ankle_ft
        if o.force_sigma_n > 0 or o.torque_sigma_nm > 0:
            w += sc.ft_rng.normal(0.0, 1.0, 6) * np.repeat([o.force_sigma_n, o.torque_sigma_nm], 3)
        return w

    def ankle_wrenches(self) -> np.ndarray:
        """(12,) `ankle_wrench` of the left then the right ankle."""
        return np.concatenate([self.ankle_wrench(s) for s in ("left", "right")])

    @staticmethod
    def mean_ankle_wrenches(samples: list[np.ndarray]) -> dict[str, np.ndarray]:
        """Side -> (6,) mean over a window of `ankle_wrenches` samples."""
        a = np.mean(samples, axis=0)
        return {"left": a[:6], "right": a[6:]}

    def encoder_configuration(self, encoders: np.ndarray) -> np.ndarray:
        """Planning configuration with the encoder angles and the base from the left sole."""
        joints = dict(zip(self.scene.joint_names, encoders))
        return self.planning.configuration(joints, self.planning.base_from_foot(joints))

    def standing_configuration(self) -> np.ndarray:
        """The stance (`standing_configuration`)."""
        return standing_configuration(self.planning, self.ik)

    def stand(self, q_ref: np.ndarray | None = None, settle_s: float = 1.0) -> None:
        """Place the true robot at ``q_ref`` (default: half-sitting) and let it settle under
        the servos. The welds pull the right sole in (the true legs do not close on the
        nominal angles); the controller then takes its right-sole target from the encoders
        (`track_closure`) and settles again, without the legs fighting the floor."""
        for s in ("left", "right"):
            self.ik.set_foot_target(s, pin.SE3(self.scene.bench.foot_in_world(s)))
        self.place(self.standing_configuration() if q_ref is None else q_ref)
        n = int(round(0.5 * settle_s / self.scene.model.opt.timestep))
        self.step(n)
        self.track_closure(self.encoders(), rate=1.0)
        self.servo.refresh()
        self.command(self.ik.project(self.q_ref))
        self.step(n)

    def track_closure(self, encoders: np.ndarray, rate: float = CLOSURE_RATE) -> None:
        """Hold the right sole, in the planning model, where the encoders say it is relative
        to the left one. Both soles are fixed, so the measured legs close the true chain;
        the planning model's legs close it somewhere else (its geometry is wrong), and
        commanding its closure would make the leg servos fight the floor, up to their
        effort limits. ``rate`` is the low-pass fraction applied per call."""
        r = self.planning
        q = self._closure_q
        q[self._enc_iq] = encoders
        d = self._closure_data  # its own data: the controller's stays at the reference
        pin.framesForwardKinematics(r.model, d, q)
        T_left = self._T_left_standing
        if self.level_base:
            T_left = self._tilted_left_sole(T_left, d.oMf[self._soles[0]])
        T_lr = d.oMf[self._soles[0]].actInv(d.oMf[self._soles[1]])
        for k, (side, target) in enumerate((("left", T_left), ("right", T_left * T_lr))):
            old = self.ik.feet[k][1]
            self.ik.set_foot_target(side, old * pin.exp6(rate * pin.log6(old.actInv(target))))

    def _tilted_left_sole(self, T_left: pin.SE3, T_base_sole: pin.SE3) -> pin.SE3:
        """Where the planning model must believe the left sole is (tilted about its own
        origin) for its base to have the orientation the IMU reads. The true legs' rotation
        errors tilt the whole standing robot by degrees (its CoM moves by centimetres): with
        this belief the IK's CoM and hand tasks act in the true, level world."""
        R_imu = self.base_orientation()
        R_plan = T_left.rotation @ T_base_sole.rotation.T  # base, the sole where it should be
        return pin.SE3(R_imu @ R_plan.T @ T_left.rotation, T_left.translation)

    def base_orientation(self) -> np.ndarray:
        """3x3 orientation of base_link in the world from its IMU (noise-free)."""
        sc = self.scene
        R = np.zeros(9)
        mujoco.mju_quat2Mat(R, sc.data.xquat[self._base_body])
        return R.reshape(3, 3)

    def place(self, q_ref: np.ndarray) -> None:
        """Teleport the true robot to the joints of ``q_ref`` (left sole at its standing
        placement, true kinematics), at rest, with the servos holding ``q_ref``."""
        sc = self.scene
        m, d = sc.model, sc.data
        mujoco.mj_resetData(m, d)
        d.qpos[sc.qpos_adr] = self.servo.joint_references(q_ref)
        d.qpos[3:7] = [1, 0, 0, 0]
        mujoco.mj_kinematics(m, d)
        b = m.body(get_chain("left").foot_frame).id
        T_base_sole = pose_to_matrix(d.xpos[b], d.xquat[b])
        T_world_base = sc.bench.foot_in_world("left") @ np.linalg.inv(T_base_sole)
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, np.ascontiguousarray(T_world_base[:3, :3]).ravel())
        d.qpos[0:3], d.qpos[3:7] = T_world_base[:3, 3], quat
        self.servo.refresh()
        self.command(q_ref)
        mujoco.mj_forward(m, d)
