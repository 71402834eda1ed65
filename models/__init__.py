"""Robot models: where the TALOS description lives, the calibrated chains, the bench, and the
geometric error model (`parameters`, `geometric_errors`, `lie`, `tree`, `urdf`).

The bottom layer: may import only the basics (`planecal.core.errors`, `planecal.core.atomic`).
"""

from planecal.models.bench import (
    TABLE_PLANE,
    Bench,
    BenchPlane,
    Gripper,
    Table,
    standing_foot_placements,
)
from planecal.models.chains import CHAIN_NAMES, Chain, get_chain
from planecal.models.talos import (
    IDLE_ELBOW_RAD,
    PACKAGE_ROOT,
    SRDF_PATH,
    URDF_PATH,
    disabled_collision_pairs,
    half_sitting,
    half_sitting_base_pose,
    idle_arm_posture,
    joint_limits,
    load_pinocchio_model,
    urdf_text,
)

__all__ = [
    "CHAIN_NAMES",
    "IDLE_ELBOW_RAD",
    "PACKAGE_ROOT",
    "SRDF_PATH",
    "TABLE_PLANE",
    "URDF_PATH",
    "Bench",
    "BenchPlane",
    "Chain",
    "Gripper",
    "Table",
    "disabled_collision_pairs",
    "get_chain",
    "half_sitting",
    "half_sitting_base_pose",
    "idle_arm_posture",
    "joint_limits",
    "load_pinocchio_model",
    "standing_foot_placements",
    "urdf_text",
]
