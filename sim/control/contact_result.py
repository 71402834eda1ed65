"""What one played contact returns: an outcome, the recorded measurement, the ground truth and
the time series. Every outcome is a result, never an exception.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal, get_args

import numpy as np

REASONS = {
    "ok": "3-point contact reached, recorded and released",
    "unreachable": "the planner found no posture putting the contact frame on the target",
    "joint_limit": "a posture or a reference left the joint limits",
    "torque_limit": "a posture needs more gravity torque than a joint's effort limit",
    "never_touched": "descended past the expected table without feeling a contact",
    "no_three_point_contact": "the wrist moments did not vanish before the alignment timeout",
    "excessive_force": "the normal force exceeded its configured bound",
    "collision": "a robot part other than the fingertips touched the table",
    "weld_violation": "a sole moved away from its standing placement",
    "balance_violation": "the feet's centre of pressure left the support polygon",
    "unstable": "the simulation diverged or MuJoCo raised a warning",
    "timeout": "the whole contact took longer than allowed",
    "motion_unreachable": "no transfer pose above the goal (planned, not played)",
    "motion_torque": "the planned motion needs too much gravity torque (not played)",
    "motion_joint_limit": "the planned motion leaves the joint limits (not played)",
    "motion_collision": "the planned motion comes closer than the clearance (not played)",
    "motion_balance": "the planned centre of pressure leaves the margin (not played)",
}
"""The fixed vocabulary of `ContactResult.reason`, with what each means."""

Phase = Literal["free", "descend", "align", "record", "release", "done"]
"""A controller phase."""
PHASES: tuple[str, ...] = get_args(Phase)
"""Controller phases, in order; `TimeSeries.phase` holds indices into this tuple."""


@dataclass(frozen=True)
class GroundTruth:
    """The truth at the recorded instant, which the calibration never sees.

    Attributes:
        touching: (3,) which fingertips touch the table top (an edge contact does not count).
        penetration_m: (3,) penetration of each fingertip [m].
        fingertip_force_n: (3,) normal force on each fingertip [N].
        z_m, roll_rad, pitch_rad: the true contact frame in the true plane frame.
        peak_force_n: largest total normal force on the fingertips over the contact [N].
        weld_violation_m, weld_violation_rad: largest sole displacement over the contact.
        balance_margin_m: smallest distance of the feet's centre of pressure inside the support
            polygon over the contact [m].
    """

    touching: np.ndarray
    penetration_m: np.ndarray
    fingertip_force_n: np.ndarray
    z_m: float
    roll_rad: float
    pitch_rad: float
    peak_force_n: float
    weld_violation_m: float
    weld_violation_rad: float
    balance_margin_m: float

    @property
    def three_point(self) -> bool:
        """Whether all three fingertips touch the table."""
        return bool(np.all(self.touching))

    @property
    def tilt_rad(self) -> float:
        """Angle [rad] between the contact normal and the plane normal."""
        c = np.cos(self.roll_rad) * np.cos(self.pitch_rad)
        return float(np.arccos(np.clip(c, -1.0, 1.0)))

    def to_json_dict(self) -> dict:
        """Report entry in display units (mm, deg)."""
        return {
            "touching": self.touching.tolist(),
            "three_point": self.three_point,
            "penetration_mm": (1e3 * self.penetration_m).tolist(),
            "fingertip_force_n": self.fingertip_force_n.tolist(),
            "z_mm": 1e3 * self.z_m,
            "roll_deg": float(np.degrees(self.roll_rad)),
            "pitch_deg": float(np.degrees(self.pitch_rad)),
            "tilt_deg": float(np.degrees(self.tilt_rad)),
            "peak_force_n": self.peak_force_n,
            "weld_violation_mm": 1e3 * self.weld_violation_m,
            "weld_violation_deg": float(np.degrees(self.weld_violation_rad)),
            "balance_margin_mm": 1e3 * self.balance_margin_m,
        }


@dataclass
class TimeSeries:
    """Per-control-tick log, for plots and the Rerun recording (each field a list while
    recording, a numpy array once frozen).

    Attributes:
        t_s: simulated time [s].
        phase: index into `PHASES`.
        force_n: (T, 3) estimated external force in the contact frame [N].
        moment_nm: (T, 3) estimated external moment about the contact origin [N m].
        normal_distance_m: true height of the contact frame above the true plane [m].
        true_force_n: true total normal force on the fingertips [N].
        n_touching: how many fingertips touch.
        encoders_rad: (T, 32) encoder samples (scene joint order).
    """

    t_s: list | np.ndarray = field(default_factory=list)
    phase: list | np.ndarray = field(default_factory=list)
    force_n: list | np.ndarray = field(default_factory=list)
    moment_nm: list | np.ndarray = field(default_factory=list)
    normal_distance_m: list | np.ndarray = field(default_factory=list)
    true_force_n: list | np.ndarray = field(default_factory=list)
    n_touching: list | np.ndarray = field(default_factory=list)
    encoders_rad: list | np.ndarray = field(default_factory=list)

    def append(self, **row) -> None:
        """Append one tick: a value per field, by field name."""
        for k, v in row.items():
            getattr(self, k).append(v)

    def frozen(self) -> TimeSeries:
        """A copy whose fields are numpy arrays."""
        return TimeSeries(**{k: np.asarray(v) for k, v in vars(self).items()})

    def as_arrays(self) -> dict[str, np.ndarray]:
        """Field name -> numpy array (for ``np.savez``: no pickles)."""
        return {k: np.asarray(v) for k, v in vars(self).items()}


@dataclass(frozen=True)
class ContactResult:
    """Outcome of `planecal.sim.play_contact`.

    Attributes:
        success: the 3-point contact was reached, recorded and released.
        reason: one of `REASONS` ("ok" on success).
        detail: one line with the numbers behind the reason.
        side: the chain.
        q_encoders: (15,) chain joints [rad] in chain order, averaged over the recording
            window (what the calibration consumes); None when nothing was recorded.
        joint_encoders: all 32 averaged encoders by joint name.
        wrench_mean: (6,) mean external force [N] and moment [N m] in the contact frame.
        truth: the ground truth at the recorded instant (None when nothing was recorded).
        sim_time_s: simulated duration of the contact [s].
        wall_time_s: wall-clock duration [s].
        series: the time series.
        ankle_wrenches: side -> (6,) mean ankle F/T wrench over the recording window, with
            the sensors' noise: what the sole applies to the leg, force [N] and moment [N m]
            about the sole origin in the sole frame (`planecal.sim.SimRobot.ankle_wrench`);
            None when nothing was recorded.
        plane: the contact plane ("table", or a further plane of the bench: its summary
            then names it as ``plane``; a table contact's summary is as before planes).
    """

    success: bool
    reason: str
    detail: str
    side: str
    q_encoders: np.ndarray | None
    joint_encoders: dict[str, float] | None
    wrench_mean: np.ndarray | None
    truth: GroundTruth | None
    sim_time_s: float
    wall_time_s: float
    series: TimeSeries
    ankle_wrenches: dict[str, np.ndarray] | None = None
    plane: str = "table"

    def __post_init__(self):
        if self.reason not in REASONS:
            raise ValueError(f"unknown contact outcome {self.reason!r}; valid: {list(REASONS)}")

    def to_json_dict(self) -> dict:
        """Summary without the time series."""
        return {
            "success": self.success,
            "reason": self.reason,
            "detail": self.detail,
            "side": self.side,
            "q_encoders": None if self.q_encoders is None else self.q_encoders.tolist(),
            "wrench_mean": None if self.wrench_mean is None else self.wrench_mean.tolist(),
            "truth": None if self.truth is None else self.truth.to_json_dict(),
            "ankle_wrenches": None
            if self.ankle_wrenches is None
            else {s: np.asarray(w).tolist() for s, w in self.ankle_wrenches.items()},
            "sim_time_s": self.sim_time_s,
            "wall_time_s": self.wall_time_s,
            **({} if self.plane == "table" else {"plane": self.plane}),
        }
