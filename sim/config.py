"""Knobs of the virtual experiment, as frozen dataclasses with units in their names.

They are meant to become scenario keys: every field has a default that the tests and the
benchmark use, and a unit suffix.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from planecal.core.errors import PlanecalError
from planecal.sim.world.hip_flex import check_hip_flex
from planecal.sim.world.joint_compliance import check_stiffness


@dataclass(frozen=True)
class ServoGains:
    """Joint position servos (PD) and reflected rotor inertia, by joint group.

    Attributes:
        leg_kp, torso_kp, shoulder_kp, wrist_kp, head_kp, gripper_kp: stiffness [N m/rad].
        leg_kv, torso_kv, shoulder_kv, wrist_kv, head_kv, gripper_kv: damping [N m s/rad].
        leg_armature_kgm2, arm_armature_kgm2: reflected rotor inertia [kg m^2] (the URDF has
            none; real harmonic drives have some, and it steadies the 2 ms integration).
    """

    leg_kp: float = 3000.0
    leg_kv: float = 300.0
    torso_kp: float = 3000.0
    torso_kv: float = 100.0
    shoulder_kp: float = 1000.0
    shoulder_kv: float = 20.0
    wrist_kp: float = 300.0
    wrist_kv: float = 6.0
    head_kp: float = 100.0
    head_kv: float = 2.0
    gripper_kp: float = 20.0
    gripper_kv: float = 0.5
    leg_armature_kgm2: float = 0.1
    arm_armature_kgm2: float = 0.05

    def for_joint(self, joint: str) -> tuple[float, float, float]:
        """(kp [N m/rad], kv [N m s/rad], armature [kg m^2]) of one joint."""
        if joint.startswith("leg_"):
            return self.leg_kp, self.leg_kv, self.leg_armature_kgm2
        if joint.startswith("torso_"):
            return self.torso_kp, self.torso_kv, self.leg_armature_kgm2
        if joint.startswith("arm_"):
            i = int(joint.split("_")[2])
            if i <= 4:
                return self.shoulder_kp, self.shoulder_kv, self.arm_armature_kgm2
            return self.wrist_kp, self.wrist_kv, self.arm_armature_kgm2
        if joint.startswith("head_"):
            return self.head_kp, self.head_kv, self.arm_armature_kgm2
        return self.gripper_kp, self.gripper_kv, 0.01 * self.arm_armature_kgm2


@dataclass(frozen=True)
class EncoderConfig:
    """Joint encoders: what the calibration reads.

    Attributes:
        sigma_rad: standard deviation of white noise on each sample [rad].
        resolution_rad: quantisation step [rad] (0: none).
        seed: seed of the noise stream.
        cyclic_amplitude_rad: amplitude A [rad] of a once-per-revolution error of every
            encoder, the same at every sample (an eccentric code disc or gear): the reading
            of a joint at angle q is ``q + A sin(q + phase)`` (0: none).
        cyclic_phase_rad: the 32 joints' phases [rad] in scene order (needed when A > 0).
    """

    sigma_rad: float = 0.0
    resolution_rad: float = 0.0
    seed: int = 0
    cyclic_amplitude_rad: float = 0.0
    cyclic_phase_rad: tuple[float, ...] = ()

    def __post_init__(self):
        if self.sigma_rad < 0 or self.resolution_rad < 0:
            raise PlanecalError(f"encoder sigma_rad and resolution_rad must be >= 0; got {self}")
        if self.cyclic_amplitude_rad < 0 or (
            self.cyclic_amplitude_rad > 0 and not self.cyclic_phase_rad
        ):
            raise PlanecalError(
                "encoder cyclic_amplitude_rad must be >= 0, and > 0 needs one phase per joint "
                f"(cyclic_phase_rad); got {self.cyclic_amplitude_rad}, "
                f"{len(self.cyclic_phase_rad)} phases"
            )


@dataclass(frozen=True)
class ForceTorqueConfig:
    """Ankle force-torque sensors: white noise on each sample, from their own stream (so that
    the encoders' draws do not change with them).

    Attributes:
        force_sigma_n: standard deviation of each force component [N].
        torque_sigma_nm: standard deviation of each moment component [N m].
        seed: seed of the noise stream.
    """

    force_sigma_n: float = 0.0
    torque_sigma_nm: float = 0.0
    seed: int = 0

    def __post_init__(self):
        if not (self.force_sigma_n >= 0 and self.torque_sigma_nm >= 0):
            raise PlanecalError(
                f"ankle F/T force_sigma_n and torque_sigma_nm must be >= 0; got "
                f"{self.force_sigma_n}, {self.torque_sigma_nm}"
            )


@dataclass(frozen=True)
class SceneConfig:
    """Physics of the scene.

    Attributes:
        timestep_s: simulation step [s] (fixed).
        weld_solref_s: time constant [s] of the foot welds (>= 2 timesteps; 0.004 settles).
        weld_impedance: solimp d of the welds (0.9999: nearly hard; MuJoCo's 0.95 lets the
            legs' internal forces bend the soles by milliradians).
        contact_solref_s: time constant [s] of the fingertip-table contact.
        contact_solimp_width_m: solimp width [m] of that contact: the penetration at which
            the constraint reaches full stiffness (the main source of penetration).
        friction: sliding friction coefficient of fingertips and table.
        table_collision: whether the table collides at all (off for pure position checks).
        keep_visual: keep the URDF visual meshes (slower to compile, same physics).
        joint_friction_scale: factor on the URDF joint friction (MuJoCo ``frictionloss``,
            1 N m on each arm and torso joint). In full, against servo gains of 300-1000
            N m/rad, it is a dead band of 1-3 mrad that the 3-point alignment cannot resolve
            (its fine corrections are smaller); a real robot's current loops compensate most
            of it, so 20 % is kept.
        hip_flex_stiffness_nm_per_rad: stiffness [N m/rad] of a passive, unsensed hinge at
            each hip (`planecal.sim.world.hip_flex`); 0: rigid hips (no such joint at all), else in
            [500, 1e6] at a 2 ms step. `planecal.sim.TALOS_HIP_FLEX_STIFFNESS_NM_PER_RAD` is
            TALOS's.
        hip_flex_axes: which pelvis axes flex: "x" (roll) and/or "y" (pitch); both by
            default, as Villa et al. model TALOS. In double support the pitch carries the
            upper body's weight moment alone (the two hip pitch axes are one line), while
            the roll is in a closed loop with the leg servos and deflects less.
        leg_compliance_nm_per_rad, torso_compliance_nm_per_rad, arm_compliance_nm_per_rad:
            series stiffness [N m/rad] between each joint's motor-side encoder and its link, by
            group (`planecal.sim.world.joint_compliance`: legs, torso, arm joints 1-4); 0:
            rigid (no passive hinge at all).
        servos: joint servo gains.
        encoders: encoder noise.
        ankle_ft: ankle force-torque sensor noise.
    """

    timestep_s: float = 0.002
    weld_solref_s: float = 0.004
    weld_impedance: float = 0.9999
    contact_solref_s: float = 0.02
    contact_solimp_width_m: float = 0.0002
    friction: float = 0.8
    table_collision: bool = True
    keep_visual: bool = False
    joint_friction_scale: float = 0.2
    hip_flex_stiffness_nm_per_rad: float = 0.0
    hip_flex_axes: tuple[str, ...] = ("x", "y")
    leg_compliance_nm_per_rad: float = 0.0
    torso_compliance_nm_per_rad: float = 0.0
    arm_compliance_nm_per_rad: float = 0.0
    servos: ServoGains = field(default_factory=ServoGains)
    encoders: EncoderConfig = field(default_factory=EncoderConfig)
    ankle_ft: ForceTorqueConfig = field(default_factory=ForceTorqueConfig)

    def __post_init__(self):
        if not 1e-4 <= self.timestep_s <= 0.01:
            raise PlanecalError(f"timestep_s must be in [1e-4, 0.01] s; got {self.timestep_s}")
        for k in ("weld_solref_s", "contact_solref_s"):
            if getattr(self, k) < 2 * self.timestep_s:
                raise PlanecalError(
                    f"{k} must be >= 2 * timestep_s = {2 * self.timestep_s} s "
                    f"(MuJoCo's stability rule); got {getattr(self, k)}"
                )
        if self.contact_solimp_width_m <= 0 or self.friction <= 0:
            raise PlanecalError("contact_solimp_width_m and friction must be > 0")
        axes = check_hip_flex(
            self.hip_flex_stiffness_nm_per_rad, self.hip_flex_axes, self.timestep_s
        )
        object.__setattr__(self, "hip_flex_axes", axes)  # a TOML list becomes a tuple
        for k in (
            "leg_compliance_nm_per_rad",
            "torso_compliance_nm_per_rad",
            "arm_compliance_nm_per_rad",
        ):
            check_stiffness(k, getattr(self, k), self.timestep_s)

    def joint_compliance(self) -> dict[str, float]:
        """Compliance group -> series stiffness [N m/rad], the rigid groups left out."""
        k = {
            "legs": self.leg_compliance_nm_per_rad,
            "torso": self.torso_compliance_nm_per_rad,
            "arms": self.arm_compliance_nm_per_rad,
        }
        return {g: v for g, v in k.items() if v > 0}


@dataclass(frozen=True)
class ContactConfig:
    """The contact state machine: free motion, go-to-contact, 3-point alignment, record, release.

    Attributes:
        control_period_s: controller period [s] (a multiple of the simulation step).
        transfer_height_m: height [m] above the goal of the approach pose that free motions
            go to (above the worst true table height the injected errors give, ~70 mm).
        approach_height_m: height [m] above the goal where the guarded descent slows down.
        free_speed_rad_s: peak joint speed [rad/s] of free motions (min-jerk profile) ...
        body_speed_rad_s: ... and of the legs and torso pitch, which carry the CoM ...
        max_cop_shift_m: ... and slow enough that the planned motion's inertia (CoM
            acceleration and angular momentum, `planecal.sim.planning.zmp`) moves the centre of
            pressure by less
            than this [m]. (A single 0.3 rad/s body cap did that too, but slowed every motion.)
        hand_speed_m_s, hand_speed_rad_s: peak hand speeds of free motions (min-jerk).
        lift_speed_m_s: speed [m/s] of the straight lift to the transfer height and of the
            guarded descent above the approach height.
        max_joint_speed_rad_s: joint speed bound [rad/s] of Cartesian motions.
        min_free_duration_s: shortest free motion [s].
        approach_settle_s: shortest rest [s] at the approach pose before taring the F/T ...
        max_settle_s: ... and the longest, if the reading is not steady earlier.
        steady_force_n: spread [N] of the F/T force over ``steady_window_s`` under which the
            reading counts as steady.
        steady_window_s: that window [s].
        descent_speed_m_s: go-to-contact speed [m/s] along the plane normal ...
        contact_zone_m: ... down to this height [m] above the planned contact, below which
            the descent slows to ...
        contact_speed_m_s: ... this [m/s] (and below: the true table can be lower than the
            planned one). At 0.05 m/s all the way, some postures hit the table at 100-170 N
            within one control period (the hand stiffly coupled to the body: a large apparent
            mass along the normal): 6 of the 10 failed contacts of `default` seeds 0-4, all but
            one the same pool row, which touched cleanly at 0.02 m/s in every replayed seed.
            About 0.8 s more per contact.
        max_acceleration_m_s2: bound [m/s^2] on the change of the descent speed.
        running_tare_s: time constant [s] of the F/T re-tare while descending free.
        contact_force_n: normal force [N] (filtered estimate) that declares a contact ...
        n_force_samples: ... when exceeded for this many consecutive samples (the paper's N_f).
        max_overtravel_m: descent [m] past the planned goal before giving up (never_touched).
            The hand's true height error with the default injected errors reaches ~70 mm.
        target_force_n: normal force [N] held during the alignment and the recording.
        wrench_filter_s: time constant [s] of the first-order filter on the F/T estimate.
        force_gain_m_per_ns: normal admittance [m/(N s)]: v_n = gain (f_n - target).
        moment_gain_rad_per_nms: rotational admittance [rad/(N m s)] once the centre of
            pressure is inside the fingertip triangle (three touch: the hand is stiff).
        inside_margin_m: how far [m] inside the triangle the centre of pressure must be to
            count as a 3-point contact (the nominal geometry is off by millimetres).
        max_angular_speed_rad_s: turning speed [rad/s] while one or two fingertips touch ...
        pivot_slowdown: ... times this each time the loaded side of the hand flips (it rocked
            past the 3-point pose), down to ...
        min_pivot_fraction: ... this fraction of ``max_angular_speed_rad_s``. At a constant
            0.08 rad/s some far, lateral postures rocked from one fingertip to the other two
            every 0.1-0.2 s for the whole timeout (12 of 191 contacts of `quick` seeds 0-3); at
            0.02 rad/s those settled, but a first touch 1-2 deg off would take seconds to turn.
        tangential_gain_m_per_ns: admittance [m/(N s)] to the tangential force ...
        torsion_gain_rad_per_nms: ... and [rad/(N m s)] to the moment about the normal: the
            hand yields to friction instead of storing it (stick-slip rocks the contact).
        max_normal_speed_m_s: bound [m/s] of the normal and tangential admittance speeds.
        moment_tolerance_nm: |moment| [N m] under which the contact counts as 3-point ...
        force_tolerance_n: ... with the normal force within this of the target [N] ...
        n_aligned_samples: ... for this many consecutive samples (the paper's N_a).
        align_timeout_s: longest alignment [s] (no_three_point_contact).
        record_settle_s: settling time [s] before the recording window (the 3-point
            admittance stays on: the hand is blocked, the contact stays regulated).
        record_window_s: averaging window [s] of encoders and F/T (the contact must stay
            within the moment and force tolerances over it, else the alignment resumes).
        release_speed_m_s: lift speed [m/s] along the normal.
        release_force_n: |force| [N] under which the hand is free ...
        release_height_m: ... once lifted by at least this [m] (for N_a samples) ...
        release_clearance_m: ... or once lifted by this [m], whatever the estimate says.
        max_force_n: bound [N] on the true normal force on the fingertips, averaged over a
            control period (excessive_force above it).
        max_weld_violation_m, max_weld_violation_rad: sole displacement bounds.
        min_balance_margin_m: smallest allowed distance [m] of the centre of pressure inside
            the support polygon (negative: beyond it, down to -0.05; welded soles do not fall).
        timeout_s: longest contact, all phases [s].
    """

    control_period_s: float = 0.008
    transfer_height_m: float = 0.12
    approach_height_m: float = 0.07
    free_speed_rad_s: float = 1.5
    body_speed_rad_s: float = 1.0
    max_cop_shift_m: float = 0.015
    hand_speed_m_s: float = 0.6
    hand_speed_rad_s: float = 1.5
    lift_speed_m_s: float = 0.15
    max_joint_speed_rad_s: float = 1.0
    min_free_duration_s: float = 0.5
    approach_settle_s: float = 0.1
    max_settle_s: float = 1.0
    steady_force_n: float = 0.1
    steady_window_s: float = 0.15
    descent_speed_m_s: float = 0.05
    contact_zone_m: float = 0.025
    contact_speed_m_s: float = 0.02
    max_acceleration_m_s2: float = 0.5
    running_tare_s: float = 0.2
    contact_force_n: float = 4.0
    n_force_samples: int = 5
    max_overtravel_m: float = 0.1
    target_force_n: float = 15.0
    wrench_filter_s: float = 0.01
    force_gain_m_per_ns: float = 0.001
    moment_gain_rad_per_nms: float = 0.03
    inside_margin_m: float = 0.003
    tangential_gain_m_per_ns: float = 0.002
    torsion_gain_rad_per_nms: float = 0.3
    max_normal_speed_m_s: float = 0.03
    max_angular_speed_rad_s: float = 0.08
    pivot_slowdown: float = 0.5
    min_pivot_fraction: float = 0.125
    moment_tolerance_nm: float = 0.05
    force_tolerance_n: float = 2.0
    n_aligned_samples: int = 5
    align_timeout_s: float = 6.0
    record_settle_s: float = 0.1
    record_window_s: float = 0.1
    release_speed_m_s: float = 0.05
    release_force_n: float = 1.5
    release_height_m: float = 0.01
    release_clearance_m: float = 0.03
    max_force_n: float = 100.0
    max_weld_violation_m: float = 1e-4
    max_weld_violation_rad: float = 1e-3
    min_balance_margin_m: float = 0.0
    timeout_s: float = 20.0

    def __post_init__(self):
        for k, v in vars(self).items():
            if not (v > 0 or (k == "min_balance_margin_m" and v >= -0.05)):
                raise PlanecalError(f"contact option {k} must be > 0; got {v}")
        if self.contact_force_n >= self.target_force_n:
            raise PlanecalError("contact_force_n must be below target_force_n")
        if self.release_clearance_m < self.release_height_m:
            raise PlanecalError("release_clearance_m must not be below release_height_m")
        if self.approach_height_m > self.transfer_height_m:
            raise PlanecalError("approach_height_m must not exceed transfer_height_m")
        for k in ("pivot_slowdown", "min_pivot_fraction"):
            if getattr(self, k) > 1:
                raise PlanecalError(f"contact option {k} must be in (0, 1]; got {getattr(self, k)}")

    @property
    def samples_averaged(self) -> int:
        """Encoder samples averaged into one recorded posture: its noise is sqrt(n) smaller
        than one sample's."""
        return max(1, int(round(self.record_window_s / self.control_period_s)))
