"""The campaign's configuration tables (besides ``[candidates]``), with units in their names.

Each dataclass is one table of a scenario file; field metadata declares what is valid
(`planecal.core.settings`). Values are in the units people write (mm, deg) and converted where the
stages want SI.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from planecal.calib.design.iroc import KRule, Replacement, SelectionMethod
from planecal.calib.model.identifiability import Remap
from planecal.calib.model.noise import NoiseModel, Weighting
from planecal.core.errors import PlanecalError
from planecal.core.settings import within
from planecal.models import Bench, BenchPlane, Gripper, Table
from planecal.models.geometric_errors import ErrorSigmas

_MM, _DEG = 1e-3, float(np.deg2rad(1.0))


@dataclass(frozen=True)
class TruthConfig:
    """``[truth]``: the injected geometric errors (standard deviations of a seeded draw).

    Defaults are near the paper's identified magnitudes (translations +-6 mm, rotations up to
    1.5 deg at 3 sigma). ``scale = 0`` makes the truth the nominal robot.
    """

    translation_sigma_mm: float = field(default=2.0, metadata=within(0.0, 50.0))
    rotation_sigma_deg: float = field(default=0.5, metadata=within(0.0, 10.0))
    contact_z_sigma_mm: float = field(default=2.0, metadata=within(0.0, 50.0))
    contact_tilt_sigma_deg: float = field(default=0.3, metadata=within(0.0, 10.0))
    plane_z_sigma_mm: float = field(default=5.0, metadata=within(0.0, 100.0))
    plane_tilt_sigma_deg: float = field(default=0.5, metadata=within(0.0, 10.0))
    clip_sigmas: float = field(default=3.0, metadata=within(0.5, 10.0))
    scale: float = field(default=1.0, metadata=within(0.0, 10.0))

    def error_sigmas(self) -> ErrorSigmas:
        """The injected-error magnitudes in SI units [m, rad], times `scale`."""
        s = self.scale
        return ErrorSigmas(
            translation_m=s * self.translation_sigma_mm * _MM,
            rotation_rad=s * self.rotation_sigma_deg * _DEG,
            contact_z_m=s * self.contact_z_sigma_mm * _MM,
            contact_tilt_rad=s * self.contact_tilt_sigma_deg * _DEG,
            plane_z_m=s * self.plane_z_sigma_mm * _MM,
            plane_tilt_rad=s * self.plane_tilt_sigma_deg * _DEG,
            clip_sigmas=self.clip_sigmas,
        )


@dataclass(frozen=True)
class PlaneConfig:
    """One entry of ``[bench] planes``: a further plane beside the table (`BenchPlane`).

    ``rpy_deg`` orients the plane frame (z out of the contact face, towards the robot) in the
    world, URDF roll, pitch, yaw: (0, 0, 0) faces up like the table, (90, 0, 0) is a vertical
    board facing -y (on the robot's left), (-90, 0, 0) one facing +y (on its right),
    (0, -90, 0) one facing -x (in front of it).
    """

    name: str
    center_m: tuple[float, float, float] = field(metadata=within(-3.0, 3.0))
    rpy_deg: tuple[float, float, float] = field(
        default=(0.0, 0.0, 0.0), metadata=within(-180.0, 180.0)
    )
    size_m: tuple[float, float] = field(default=(0.5, 0.5), metadata=within(0.05, 4.0))
    thickness_m: float = field(default=0.02, metadata=within(0.005, 0.5))

    def __post_init__(self):
        self.plane()  # a PlanecalError names what is wrong

    def plane(self) -> BenchPlane:
        """The plane as the models know it."""
        return BenchPlane(
            self.name,
            tuple(self.center_m),  # type: ignore[arg-type]
            tuple(self.rpy_deg),  # type: ignore[arg-type]
            tuple(self.size_m),  # type: ignore[arg-type]
            self.thickness_m,
        )


@dataclass(frozen=True)
class BenchConfig:
    """``[bench]``: the nominal table and gripper (the robot's feet stand at half-sitting), and
    the further planes beside the table (``planes``, none by default: the table alone)."""

    table_height_m: float = field(default=0.70, metadata=within(0.3, 1.2))
    table_center_xy_m: tuple[float, float] = field(default=(0.62, 0.0), metadata=within(-2.0, 2.0))
    table_size_xy_m: tuple[float, float] = field(default=(0.5, 1.2), metadata=within(0.05, 4.0))
    contact_depth_m: float = field(default=0.16, metadata=within(0.05, 0.4))
    fingertip_radius_m: float = field(default=0.008, metadata=within(0.001, 0.03))
    fingertip_circle_m: float = field(default=0.035, metadata=within(0.01, 0.1))
    planes: tuple[PlaneConfig, ...] = ()
    """Further planes, each ``{name, center_m, rpy_deg, size_m, thickness_m}``; the table is
    always there, as the ``table_*`` keys place it."""

    def __post_init__(self):
        planes = tuple(p if isinstance(p, PlaneConfig) else PlaneConfig(**p) for p in self.planes)
        object.__setattr__(self, "planes", planes)  # a report's echo gives them as dicts
        names = [p.name for p in planes]
        if len(set(names)) != len(names):
            raise PlanecalError(f"planes must have distinct names; got {', '.join(names)}")

    def further_planes(self) -> tuple[BenchPlane, ...]:
        """The planes beside the table, in order."""
        return tuple(p.plane() for p in self.planes)

    def bench(self) -> Bench:
        """The nominal bench: table, gripper and further planes."""
        return Bench(
            Table(
                center_xy_m=self.table_center_xy_m,
                height_m=self.table_height_m,
                size_xy_m=self.table_size_xy_m,
            ),
            Gripper(self.contact_depth_m, self.fingertip_radius_m, self.fingertip_circle_m),
            self.further_planes(),
        )


@dataclass(frozen=True)
class SelectionConfig:
    """``[selection]``: which candidates each chain plays.

    ``k_rule``: "predicted" (default) plays the fewest postures whose predicted error of the
    calibrated model on unseen postures (`planecal.calib.design.prediction`) is at most
    ``target_z_mm``, or, with no target (0), at most ``1 + floor_tolerance`` times the true
    model's floor; "full_pool" the fewest top-ranked postures whose O1 reaches the O1 of the
    whole pool (the paper's "41"), "global" the IROC maximum of O1, "paper" the paper's literal
    first-decrease rule; each is capped at ``max_per_chain``.

    ``method``: which k postures: "iroc" (the IROC ranking's top k, refined by DETMAX's
    exchange from there when ``refine``), "detmax" (DETMAX best of ``detmax_restarts`` random
    starts) or "random" (a seeded uniform k-subset): baselines at the same k.
    ``replacement``: the candidate played when a contact fails: "largest_gain" (the one that
    adds the most information to the contacts already played) or "next_ranked".
    """

    weighting: Weighting = "gls"
    k_rule: KRule = "predicted"
    max_per_chain: int = field(default=41, metadata=within(1, 2000))
    detmax_restarts: int = field(default=10, metadata=within(0, 1000))
    efficiency: float = field(default=0.9999, metadata=within(0.5, 0.999999))
    method: SelectionMethod = "iroc"
    refine: bool = True
    target_z_mm: float = field(default=0.0, metadata=within(0.0, 1000.0))
    """Predicted mean |z| of the calibrated model on unseen postures to reach [mm]; 0: use
    ``floor_tolerance``."""
    floor_tolerance: float = field(default=0.5, metadata=within(0.01, 100.0))
    replacement: Replacement = "largest_gain"


@dataclass(frozen=True)
class ExperimentConfig:
    """``[experiment]``: the virtual robot's sensors and what the model does not know."""

    encoder_sigma_deg: float = field(default=0.01, metadata=within(0.0, 5.0))
    encoder_resolution_deg: float = field(default=0.0, metadata=within(0.0, 5.0))
    hip_flex_stiffness_nm_per_rad: float = field(default=0.0, metadata=within(0.0, 1e6))
    """0: rigid hips; else passive spring-loaded hip pitch and roll of this stiffness (>= 500;
    TALOS: ~2200, Villa et al. 2022), which the geometric calibration model does not know
    about (the elastic one, ``[identification] model = "elastic"``, does)."""
    leg_compliance_nm_per_rad: float = field(default=0.0, metadata=within(0.0, 1e6))
    """0: rigid; else each leg joint is series-elastic (`planecal.sim.world.joint_compliance`):
    a passive coaxial spring of this stiffness between its motor-side encoder and its link."""
    torso_compliance_nm_per_rad: float = field(default=0.0, metadata=within(0.0, 1e6))
    """The same for the two torso joints."""
    arm_compliance_nm_per_rad: float = field(default=0.0, metadata=within(0.0, 1e6))
    """The same for the shoulder and elbow joints (arm 1-4; the wrists stay rigid)."""
    contact_force_n: float = field(default=0.0, metadata=within(0.0, 60.0))
    """Normal force [N] the admittance loop holds on the table while recording (read by
    ``planecal replay``); 0: the controller's default (`planecal.sim.ContactConfig`
    ``target_force_n``, 15 N)."""
    effort_scale: float = field(default=1.0, metadata=within(1.0, 10.0))
    """Factor on every joint's URDF effort limit, in the actuators and the controller's model
    (read by ``planecal replay``; the campaign's robot keeps the URDF's)."""
    session_table_z_sigma_mm: float = field(default=0.0, metadata=within(0.0, 50.0))
    """Height [mm] by which the table moves under the robot's soles between recording sessions
    (one per logged file): each session but the first training file plays on a table offset by
    a seeded N(0, sigma) draw (`planecal.replay.sessions`; read by ``planecal replay``)."""
    session_table_tilt_sigma_deg: float = field(default=0.0, metadata=within(0.0, 5.0))
    """The same for the table's tilt about each of its axes [deg]."""
    encoder_cyclic_deg: float = field(default=0.0, metadata=within(0.0, 5.0))
    """Amplitude [deg] of each joint encoder's once-per-revolution error: the reading is
    ``angle + A sin(angle + phase)``, one phase per joint drawn from the truth
    (`planecal.sim.EncoderConfig`); 0: none."""
    ankle_ft_force_sigma_n: float = field(default=1.0, metadata=within(0.0, 100.0))
    """Noise of each ankle F/T force component per sample [N] (averaged over a recording)."""
    ankle_ft_torque_sigma_nm: float = field(default=0.1, metadata=within(0.0, 10.0))
    """Noise of each ankle F/T moment component per sample [N m]."""


@dataclass(frozen=True)
class IdentificationConfig:
    """``[identification]``: weighting, remap and the measurement noise model of the contacts.

    ``remap``: how identified base parameters become URDF parameters. "paper" puts each on its
    independent parameter and the dependent ones at 0; "prior" (default) spreads each over the
    parameters it groups in proportion to the error model's variances
    (`planecal.calib.BaseParameters.with_prior_remap`): the same base parameters, but a URDF that
    stays plausible for whole-body planning (the validation plans with it).

    ``model``: "geometric" (default), or "elastic": the chain model with both hip-flex
    compliances of each leg (`planecal.calib.model.elastic`), loaded by the ankle F/T wrench
    recorded with each contact; the F/T noise joins the encoders' in the GLS weights.

    ``compliance_test_alpha``: with the elastic model, the flexibility is kept only where the
    data see it. The compliances' Wald statistic c' C^-1 c is chi2 with 4 dof on a rigid robot;
    below its 1 - alpha quantile the identification is the geometric model's on the same
    contacts, since compliances the data cannot tell from zero only add variance (on `default`
    seeds 0-2 they left the touch error 0.7-6.6 % above the geometric model's). 0 keeps the
    elastic model whatever the data say.

    ``contact_z_sigma_mm``, ``contact_tilt_sigma_deg``: the scatter of a settled 3-point contact
    about the table plane, beyond the encoders'. The defaults are what the simulated contacts
    give: true height rms 0.011 mm, tilt rms 0.003 deg, and with them the NEES of three `quick`
    seeds is 128, 109 and 116 for 114 dof (it was 83, 70 and 74 at 0.05 mm / 0.005 deg).
    """

    model: Literal["geometric", "elastic"] = "geometric"
    weighting: Weighting = "gls"
    remap: Remap = "prior"
    contact_z_sigma_mm: float = field(default=0.012, metadata=within(0.0, 50.0))
    contact_tilt_sigma_deg: float = field(default=0.004, metadata=within(0.0, 10.0))
    compliance_test_alpha: float = field(default=0.01, metadata=within(0.0, 0.5))

    def noise(self, experiment: ExperimentConfig, samples_averaged: int = 1) -> NoiseModel:
        """The noise of one recorded posture: white encoder (and ankle F/T) noise averaged over
        ``samples_averaged`` samples, quantisation, and the contact's own scatter."""
        root_n = np.sqrt(samples_averaged)
        return NoiseModel(
            encoder_sigma_rad=experiment.encoder_sigma_deg * _DEG / root_n,
            encoder_resolution_rad=experiment.encoder_resolution_deg * _DEG,
            contact_sigma=(
                self.contact_z_sigma_mm * _MM,
                self.contact_tilt_sigma_deg * _DEG,
                self.contact_tilt_sigma_deg * _DEG,
            ),
            wrench_sigma_n=experiment.ankle_ft_force_sigma_n / root_n,
            wrench_sigma_nm=experiment.ankle_ft_torque_sigma_nm / root_n,
        )


@dataclass(frozen=True)
class ValidationConfig:
    """``[validation]``: unseen postures played with the nominal, calibrated and true models."""

    postures_per_chain: int = field(default=9, metadata=within(1, 500))
    pose6d_postures: int = field(default=200, metadata=within(1, 100000))
    """Random in-limit postures per chain for the full 6D hand-pose error against the truth."""


@dataclass(frozen=True)
class RecordingConfig:
    """``[recording]``: what goes into recording.rrd."""

    enabled: bool = True
    candidates_logged: int = field(default=300, metadata=within(0, 100000))
