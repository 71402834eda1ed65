"""Robot models: where the TALOS description lives, and the calibrated chains."""

from planecal.errors import InvalidName, PlanecalError
from planecal.models.bench import Bench, Gripper, Table, standing_foot_placements
from planecal.models.chains import CHAIN_NAMES, Chain, get_chain
from planecal.models.talos import (
    PACKAGE_ROOT,
    SRDF_PATH,
    URDF_PATH,
    disabled_collision_pairs,
    half_sitting,
    half_sitting_base_pose,
    joint_limits,
    load_pinocchio_model,
    urdf_text,
)

__all__ = [
    "Bench",
    "Gripper",
    "InvalidName",
    "PlanecalError",
    "Table",
    "standing_foot_placements",
    "CHAIN_NAMES",
    "Chain",
    "PACKAGE_ROOT",
    "SRDF_PATH",
    "URDF_PATH",
    "disabled_collision_pairs",
    "get_chain",
    "half_sitting",
    "half_sitting_base_pose",
    "joint_limits",
    "load_pinocchio_model",
    "urdf_text",
]
