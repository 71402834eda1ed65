"""A planned contact motion's limits, certificate, plan and timing options."""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # an annotation only: planecal.sim.config checks the scene's hip flexibility
    from planecal.sim.config import ContactConfig

MOTION_REJECTIONS = (
    "motion_unreachable",
    "motion_torque",
    "motion_joint_limit",
    "motion_collision",
    "motion_balance",
)
"""Why a motion is not certified (the checks every route shares, else the direct route's first
failing check)."""


@dataclass(frozen=True)
class MotionLimitsConfig:
    """What a certified motion keeps to.

    Attributes:
        clearance_m: smallest distance [m] between bodies, and to the table, all along the
            free motion (the touching fingertips too) and the descent (but them).
        cop_margin_m: distance [m] the planned centre of pressure stays inside the feet's
            support polygon all along, the contact force at the goal included: it has to hold
            the true robot's CoM offset (~10-15 mm with the default injected errors) and the
            sway of the servoed body (~+-8 mm), measured on 890 played contacts.
        hand_table_clearance_m: distance [m] both hands keep from the table during the free
            motion (until the descent): the true hand is tens of mm off the nominal one with
            the default injected errors (up to ~70 mm in height).
        joint_margin_rad: distance [rad] every joint keeps from its limits all along, the goal
            included: the true joints sit up to 1.5 deg (3 sigma) off the nominal ones, and a
            transfer pose 14-22 mrad from the wrist's limits ran the true joint into its stop
            (an impulse that threw the centre of pressure 100 mm in 24 ms).
        descent_body_rad: largest difference [rad] of a leg or torso joint (or the base)
            between the transfer posture and the goal: the descent pulls the body to the goal's
            at 3/s, too fast for that much (2 of 13 such contacts in a quick campaign tipped the
            centre of pressure out of the feet there, none of 49 below 0.21 rad).
    """

    clearance_m: float = 0.005
    cop_margin_m: float = 0.035
    hand_table_clearance_m: float = 0.07
    joint_margin_rad: float = 0.03
    descent_body_rad: float = 0.3


@dataclass(frozen=True)
class MotionCheck:
    """The certificate of a planned motion (or why there is none)."""

    ok: bool
    reason: str
    """"ok" or one of `MOTION_REJECTIONS`."""
    detail: str
    route: str = ""
    cop_margin_min_m: float = np.nan
    clearance_min_m: float = np.nan
    torque_ratio_max: float = np.nan


@dataclass(frozen=True)
class ContactMotion:
    """A planned contact motion: the free motion's waypoints and durations, then the descent.

    Attributes:
        side: the touching hand.
        q_goal: the goal posture (planning configuration).
        q_transfer: the posture with the hand ``transfer_height`` above the goal.
        waypoints: postures the free motion goes to in turn (the last is ``q_transfer``).
        durations_s: duration [s] of each segment.
        check: its certificate.
        plane: the contact plane the hand goes to ("table" or a further plane of the bench):
            the played contact descends along its normal and declares its fingertips on it.
    """

    side: str
    q_goal: np.ndarray
    q_transfer: np.ndarray
    waypoints: tuple[np.ndarray, ...]
    durations_s: tuple[float, ...]
    check: MotionCheck
    plane: str = "table"

    @property
    def duration_s(self) -> float:
        """Total duration [s] of the motion."""
        return float(sum(self.durations_s))


@dataclass(frozen=True)
class MotionTimingConfig:
    """The `ContactConfig` a planned motion depends on, and only those: the pool key hashes
    their values (`planecal.sim.candidates.cache`), so the contact-phase options (descent,
    alignment, recording) can change without rebuilding a pool, and reading any other option
    here fails (an AttributeError) instead of certifying with an unhashed value."""

    transfer_height_m: float
    approach_height_m: float
    free_speed_rad_s: float
    body_speed_rad_s: float
    max_cop_shift_m: float
    hand_speed_m_s: float
    hand_speed_rad_s: float
    min_free_duration_s: float
    target_force_n: float

    @classmethod
    def of(cls, options: ContactConfig | MotionTimingConfig) -> MotionTimingConfig:
        """The timing values of ``options`` (a `ContactConfig` or a `MotionTimingConfig`)."""
        return cls(**{f.name: getattr(options, f.name) for f in fields(cls)})
