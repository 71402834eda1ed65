"""The calibration bench: where the feet stand, where the table is, what the gripper looks like.

World frame: the SRDF's, z up, the robot facing +x, ``base_link`` above the origin at
half-sitting. Both soles stand flat on the floor (z = 0) at their half-sitting x, y and yaw.
The table-plane frame has z up (out of the table top); the contact frame of a hand has its z
along the tool frame's z, which points away from the table at a contact (as in the real TALOS
logs), so a true contact is: contact frame = plane frame up to a yaw and an in-plane slide.
"""

from __future__ import annotations

import functools
import re
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from planecal.core.errors import PlanecalError
from planecal.models.chains import get_chain
from planecal.models.lie import rpy_to_matrix
from planecal.models.talos import half_sitting, half_sitting_base_pose, load_pinocchio_model

TABLE_PLANE = "table"
"""Name of the table's plane: always the first plane of a bench, its parameters
``<side>_plane.z|roll|pitch``."""
PLANE_NAME = re.compile(r"[a-z][a-z0-9_]{0,31}")
"""What a further plane's name may be: a lower-case identifier of at most 32 characters."""


@dataclass(frozen=True)
class Gripper:
    """Rigid three-finger gripper fixed to ``wrist_<side>_ft_tool_link``.

    Attributes:
        contact_depth_m: distance [m] from the tool frame to the contact plane, along -z_tool.
        fingertip_radius_m: radius [m] of each spherical steel fingertip.
        fingertip_circle_m: radius [m] of the circle through the three fingertip centres.
    """

    contact_depth_m: float = 0.16
    fingertip_radius_m: float = 0.008
    fingertip_circle_m: float = 0.035

    def __post_init__(self):
        for k in ("contact_depth_m", "fingertip_radius_m", "fingertip_circle_m"):
            v = getattr(self, k)
            if not (np.isfinite(v) and v > 0):
                raise PlanecalError(f"gripper {k} must be > 0; got {v}")

    def contact_in_tool(self) -> np.ndarray:
        """4x4 nominal contact frame in the tool frame: a pure offset along -z_tool."""
        T = np.eye(4)
        T[2, 3] = -self.contact_depth_m
        return T

    def fingertip_centers_in_contact(self) -> np.ndarray:
        """(3, 3) fingertip sphere centres [m] in the contact frame: the spheres touch z = 0."""
        a = np.deg2rad([90.0, 210.0, 330.0])
        r, rho = self.fingertip_radius_m, self.fingertip_circle_m
        return np.column_stack([rho * np.cos(a), rho * np.sin(a), np.full(3, r)])


@dataclass(frozen=True)
class Table:
    """A flat table in front of the robot.

    Attributes:
        center_xy_m: table-top centre in the world [m].
        height_m: table-top height above the floor [m].
        size_xy_m: table-top extent along world x and y [m].
        thickness_m: slab thickness [m].
    """

    center_xy_m: tuple[float, float] = (0.62, 0.0)
    height_m: float = 0.70
    size_xy_m: tuple[float, float] = (0.5, 1.2)
    thickness_m: float = 0.04

    def __post_init__(self):
        if not (0.2 < self.height_m < 1.5) or min(self.size_xy_m) <= 0 or self.thickness_m <= 0:
            raise PlanecalError(f"table height must be in (0.2, 1.5) m and sizes > 0; got {self}")

    def plane_in_world(self) -> np.ndarray:
        """4x4 nominal table-plane frame (on the top surface, z up) in the world."""
        T = np.eye(4)
        T[:3, 3] = [self.center_xy_m[0], self.center_xy_m[1], self.height_m]
        return T

    def grid_targets(self, n_x: int, n_y: int, margin_m: float = 0.08) -> np.ndarray:
        """(n_x * n_y, 2) target points [m] in the plane frame, a grid inside the margin."""
        hx = self.size_xy_m[0] / 2 - margin_m
        hy = self.size_xy_m[1] / 2 - margin_m
        if hx <= 0 or hy <= 0:
            raise PlanecalError(
                f"table {self.size_xy_m} m has no room inside a {margin_m} m margin"
            )
        xs = np.linspace(-hx, hx, n_x) if n_x > 1 else np.zeros(1)
        ys = np.linspace(-hy, hy, n_y) if n_y > 1 else np.zeros(1)
        return np.array([(x, y) for x in xs for y in ys])


@dataclass(frozen=True)
class BenchPlane:
    """A flat board of the bench beside the table: a wall, a tilted panel, a corner's face.

    Its plane frame sits at the centre of the contact face, z along the face's outward normal
    (towards the robot, away from the board), x and y along its edges. A contact on it is the
    contact frame on that frame, as on the table.

    Attributes:
        name: its name (`PLANE_NAME`, not "table"): its parameters are
            ``<side>_plane_<name>.z|roll|pitch``.
        center_m: centre of the contact face in the world [m].
        rpy_deg: orientation of the plane frame in the world, URDF roll, pitch, yaw [deg]
            (0, 0, 0: facing up like the table; (90, 0, 0): a vertical board facing -y).
        size_m: extent of the face along the plane frame's x and y [m].
        thickness_m: board thickness behind the face [m].
    """

    name: str
    center_m: tuple[float, float, float]
    rpy_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)
    size_m: tuple[float, float] = (0.5, 0.5)
    thickness_m: float = 0.02

    def __post_init__(self):
        if not isinstance(self.name, str) or not PLANE_NAME.fullmatch(self.name):
            raise PlanecalError(
                f"plane name {self.name!r} must be a lower-case identifier (a-z, 0-9, _; "
                "at most 32 characters, starting with a letter)"
            )
        if self.name == TABLE_PLANE:
            raise PlanecalError(
                f"plane name {TABLE_PLANE!r} is the table's ([bench] table_* keys); "
                "name a further plane otherwise"
            )
        values = (*self.center_m, *self.rpy_deg, *self.size_m, self.thickness_m)
        if len(self.center_m) != 3 or len(self.rpy_deg) != 3 or len(self.size_m) != 2:
            raise PlanecalError(
                f"plane {self.name!r} needs center_m (3 values), rpy_deg (3) and size_m (2)"
            )
        if not all(np.isfinite(v) for v in values):
            raise PlanecalError(f"plane {self.name!r} has a non-finite pose or size")
        if min(self.size_m) <= 0 or self.thickness_m <= 0:
            raise PlanecalError(f"plane {self.name!r} sizes and thickness must be > 0")
        base = np.asarray(half_sitting_base_pose()[:3], dtype=float)
        T = self.plane_in_world()
        ahead_m = float(T[:3, 2] @ (base - T[:3, 3]))
        if ahead_m <= 0:
            raise PlanecalError(
                f"plane {self.name!r} faces away from the robot: its normal (rpy_deg "
                f"{list(self.rpy_deg)}) must point to the robot's base, which lies "
                f"{-ahead_m:.3f} m behind its face"
            )

    def plane_in_world(self) -> np.ndarray:
        """4x4 nominal plane frame (on the contact face, z out of it) in the world."""
        T = np.eye(4)
        T[:3, :3] = rpy_to_matrix(np.deg2rad(self.rpy_deg))
        T[:3, 3] = self.center_m
        return T


@dataclass(frozen=True)
class Bench:
    """Table, gripper and standing feet: the nominal geometry every stage agrees on."""

    table: Table = field(default_factory=Table)
    gripper: Gripper = field(default_factory=Gripper)
    planes: tuple[BenchPlane, ...] = ()
    """Further planes beside the table (none: the table alone), each a contact plane of its
    own: the candidates draw targets on them and the contacts push along their normals."""

    def __post_init__(self):
        planes = tuple(self.planes)
        object.__setattr__(self, "planes", planes)
        names = [p.name for p in planes]
        if len(set(names)) != len(names):
            raise PlanecalError(f"planes must have distinct names; got {', '.join(names)}")

    @property
    def plane_names(self) -> tuple[str, ...]:
        """Every contact plane of the bench: the table first, then the further planes."""
        return (TABLE_PLANE, *(p.name for p in self.planes))

    def plane(self, name: str) -> BenchPlane:
        """The further plane ``name`` (the table is not a `BenchPlane`: see `plane_in_world`)."""
        for p in self.planes:
            if p.name == name:
                return p
        raise PlanecalError(
            f"no further plane {name!r} on the bench; valid: "
            f"{', '.join(self.plane_names[1:]) or 'none (the table alone)'}"
        )

    def plane_in_world(self, name: str = TABLE_PLANE) -> np.ndarray:
        """4x4 nominal frame (on the contact face, z out of it) of contact plane ``name``."""
        if name == TABLE_PLANE:
            return self.table.plane_in_world()
        return self.plane(name).plane_in_world()

    def foot_in_world(self, side: str) -> np.ndarray:
        """4x4 standing placement of ``<side>_sole_link``: flat on the floor at half-sitting."""
        return standing_foot_placements()[get_chain(side).side].copy()

    def support_vertices(self, footprint_in_sole) -> np.ndarray:
        """(V, 2) counter-clockwise support polygon [m] in the world: the convex hull of both
        feet's footprints at their standing placements.

        Args:
            footprint_in_sole: ``side -> (K, 2)`` footprint corners [m] in that sole's frame
                (the candidates take them from the nominal collision hulls, the simulation from
                the true scene's meshes).
        """
        from scipy.spatial import ConvexHull

        pts = []
        for side in ("left", "right"):
            F = self.foot_in_world(side)
            pts.append(footprint_in_sole(side) @ F[:2, :2].T + F[:2, 3])
        P = np.vstack(pts)
        return P[ConvexHull(P).vertices]

    def plane_in_foot(self, side: str) -> np.ndarray:
        """4x4 nominal table-plane frame in the chain's foot frame."""
        return self.in_foot(side, self.table.plane_in_world())

    def in_foot(self, side: str, T_world: np.ndarray) -> np.ndarray:
        """4x4 pose in the chain's foot frame of a frame ``T_world`` given in the world (a
        further plane's, `BenchPlane.plane_in_world`)."""
        F = self.foot_in_world(side)
        Finv = np.eye(4)
        Finv[:3, :3] = F[:3, :3].T
        Finv[:3, 3] = -F[:3, :3].T @ F[:3, 3]
        return Finv @ T_world

    def contact_in_tool(self, side: str) -> np.ndarray:
        """4x4 nominal contact frame in ``wrist_<side>_ft_tool_link`` (same gripper both sides)."""
        get_chain(side)
        return self.gripper.contact_in_tool()


@functools.cache
def standing_foot_placements() -> dict[str, np.ndarray]:
    """Half-sitting sole placements made flat (roll = pitch = 0) on the floor (z = 0)."""
    model = load_pinocchio_model()
    data = model.createData()
    q = np.zeros(model.nq)
    for name, v in half_sitting().items():
        if model.existJointName(name):
            q[model.joints[model.getJointId(name)].idx_q] = v
    pin.framesForwardKinematics(model, data, q)
    base = half_sitting_base_pose()
    T_wb = pin.XYZQUATToSE3(base)  # SRDF order: xyz + quaternion xyzw, as Pinocchio's
    out = {}
    for side in ("left", "right"):
        T = (T_wb * data.oMf[model.getFrameId(f"{side}_sole_link")]).homogeneous
        yaw = np.arctan2(T[1, 0], T[0, 0])
        F = np.eye(4)
        F[:2, :2] = [[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]]
        F[:2, 3] = T[:2, 3]
        out[side] = F
    return out
