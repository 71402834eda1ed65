"""Candidate posture pool: whole-body quasi-static contact IK (CasADi/IPOPT) with balance,
joint-limit, contact and collision checks, run in parallel, cached on disk.

May import: `planecal.calib.model` and `planecal.calib.design` (the pool file, the chain model
that re-verifies contacts), `planecal.sim.world` (the MuJoCo re-check), `planecal.models`, and
the basics (`planecal.errors`, `planecal.atomic`, `planecal.paths`, `planecal.settings`).
"""

from planecal.sim.candidates.attempt import (
    ACCEPTED,
    REJECTIONS,
    Attempt,
    AttemptSettings,
    CandidateSampler,
    attempt_rng,
)
from planecal.sim.candidates.cache import build_pool, pool_key
from planecal.sim.candidates.collision import Clearance, CollisionScene, free_flyer_model
from planecal.sim.candidates.config import CandidatesConfig
from planecal.sim.candidates.generate import TargetState, assemble_pool, generate_pool
from planecal.sim.candidates.mujoco_check import MujocoCheck
from planecal.sim.candidates.posture_ik import IKSettings, PostureIK, PostureSolution
from planecal.sim.candidates.support import SupportPolygon, footprint_in_sole, support_polygon
from planecal.sim.candidates.verify import PoolVerification, verify_pool
from planecal.sim.candidates.wholebody import WholeBodyKinematics

__all__ = [
    "ACCEPTED",
    "REJECTIONS",
    "Attempt",
    "AttemptSettings",
    "CandidateSampler",
    "CandidatesConfig",
    "Clearance",
    "CollisionScene",
    "IKSettings",
    "PostureSolution",
    "MujocoCheck",
    "PoolVerification",
    "PostureIK",
    "SupportPolygon",
    "TargetState",
    "WholeBodyKinematics",
    "assemble_pool",
    "attempt_rng",
    "build_pool",
    "footprint_in_sole",
    "free_flyer_model",
    "generate_pool",
    "pool_key",
    "support_polygon",
    "verify_pool",
]
