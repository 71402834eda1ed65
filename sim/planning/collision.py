"""Collision and clearance checks of a standing posture on the nominal scene (Pinocchio + coal).

MuJoCo collides meshes as their convex hulls, so every URDF collision mesh is replaced by its
convex hull here too (distances are ~270x faster than on the meshes). The SRDF's disabled pairs
are removed. The bench adds:

- the rigid three-finger gripper: per hand, three fingers ending in the fingertip spheres of
  `planecal.models.Gripper`, modelled as capsules of the fingertip radius from the bottom of the
  gripper
  base down to each fingertip centre (the capsule's end cap is the fingertip sphere). They replace
  the URDF's own two-finger gripper fingers (``gripper_<side>_inner_*`` and
  ``gripper_<side>_fingertip_*``), which reach 0.18 m below the tool frame, 2 cm past the bench's
  contact plane: with them every contact would go through the table;
- the table slab (a box) fixed in the world, and each further plane of the bench
  (`planecal.models.Bench.planes`) as a board (a box behind its contact face).

The fingertips of the contacting hand are the only robot geometry allowed to touch the table or
a board (any of them: the contact IK keeps the fingertips of a board contact at least the target
margin from the board's edges and the table, and the played contact declares them on its own
plane only); every other pair must stay at least a minimum clearance apart. "table" distances
below are to any of these fixed bodies.

A query computes exact distances (GJK/EPA) only for the pairs that can hold the minimum: every
pair's distance is bounded below by its bounding spheres' distance, and pairs are visited in the
order of that bound until the bound passes the smallest distance found (~53 of 811 pairs on pool
postures; the same minimum as all pairs, 2.8 -> 0.64 ms per posture, measured; most of the old
time was building fresh geometry data per query and reading back every pair's result).

Along a path the bound is tighter still: a pair's distance computed at the previous query, less
how far each of its two geometries can have moved since (its bounding sphere's centre shift plus
``2 sin(angle / 2)`` times its radius for the rotation), bounds it below too. The motion
certificate's samples are 25 ms apart: of the exact distances the sphere bound alone asked for,
99.9 % came out above the 10 mm cap (measured on 4 quick-pool motions), and those are what the
coherence bound skips. The minimum is the same (a skipped pair is provably farther than it).
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import coal
import numpy as np
import pinocchio as pin

from planecal.core.errors import PlanecalError
from planecal.models import SRDF_PATH, URDF_PATH, Bench, get_chain
from planecal.models.talos import SHARE_DIR

REPLACED_GRIPPER_PARTS = ("_inner_", "_fingertip_")
TABLE_NAME = "table"
BOUND_SLACK_M = 1e-4
"""A pair is skipped only when its sphere bound exceeds the smallest distance found by this much
(GJK's distances are exact to ~1e-6 m, the bound is exact)."""


def finger_name(side: str, i: int) -> str:
    """Name of bench fingertip ``i`` of ``side`` in the collision scene."""
    return f"{side}_bench_finger_{i}"


class Clearance(NamedTuple):
    """Smallest distances [m] of one posture (negative: penetration depth)."""

    self_m: float
    """Smallest distance between two robot bodies (SRDF-disabled pairs excluded)."""
    table_m: float
    """Smallest distance between the table and the robot, the contacting fingertips excluded."""
    self_pair: tuple[str, str]
    table_pair: tuple[str, str]
    hand_table_m: float = np.inf
    """Smallest distance between the table and either hand (fingertips, gripper, wrist), when
    asked for (`CollisionScene.clearance`'s ``hand_cap_m``)."""
    hand_table_pair: tuple[str, str] = ("", "")

    @property
    def min_m(self) -> float:
        """Smallest of the self and table distances [m]."""
        return min(self.self_m, self.table_m)


@functools.cache
def _robot_geometry() -> tuple[pin.Model, pin.GeometryModel]:
    model = pin.buildModelFromUrdf(str(URDF_PATH), pin.JointModelFreeFlyer())
    geom = pin.buildGeomFromUrdf(
        model, str(URDF_PATH), pin.GeometryType.COLLISION, package_dirs=[str(SHARE_DIR)]
    )
    for g in geom.geometryObjects:
        if isinstance(g.geometry, coal.BVHModelBase):
            # the true hull (qhull); buildConvexRepresentation would take the mesh's own
            # triangles as a convex polytope, and GJK then misses penetrations of non-convex
            # meshes (found: 19.5 mm reported for an 11 mm penetration, head vs gripper)
            g.geometry.buildConvexHull(True, "Qt")
            g.geometry = g.geometry.convex
    return model, geom


def free_flyer_model() -> pin.Model:
    """TALOS with a free-flyer root: q = base xyz, quaternion xyzw, then the revolute joints."""
    return _robot_geometry()[0]


def convex_geometry(link: str) -> np.ndarray:
    """(K, 3) vertices [m] of the convex hull of a link's collision mesh, in the link frame."""
    model, geom = _robot_geometry()
    for g in geom.geometryObjects:
        if model.frames[g.parentFrame].name == link and isinstance(g.geometry, coal.Convex):
            M = (model.frames[g.parentFrame].placement.inverse() * g.placement).homogeneous
            P = np.array(g.geometry.points())
            return P @ M[:3, :3].T + M[:3, 3]
    raise PlanecalError(f"link {link!r} has no convex collision mesh")


def hand_prefixes(side: str) -> tuple[str, ...]:
    """Name prefixes of the bodies the bench fingers are rigidly part of."""
    return (f"gripper_{side}_", f"wrist_{side}_", f"arm_{side}_7_")


def is_replaced_gripper_part(name: str) -> bool:
    """True for the URDF gripper's finger links, replaced by the bench fingers."""
    return name.startswith("gripper_") and any(p in name for p in REPLACED_GRIPPER_PARTS)


def finger_segments_in_tool(side: str, bench: Bench) -> np.ndarray:
    """(3, 2, 3) per bench finger: fingertip centre and top of its capsule [m], tool frame.

    The top is the bottom of the gripper base's collision hull; the fingertip centres are the
    bench gripper's (`planecal.models.Gripper.fingertip_centers_in_contact`)."""
    model = free_flyer_model()
    tool = model.frames[model.getFrameId(get_chain(side).tool_frame)]
    base = model.frames[model.getFrameId(f"gripper_{side}_base_link")]
    top_z = float(
        (tool.placement.inverse() * base.placement).translation[2]
        + convex_geometry(f"gripper_{side}_base_link")[:, 2].min()
    )
    T = bench.contact_in_tool(side)
    out = []
    for c in bench.gripper.fingertip_centers_in_contact():
        tip = T[:3, :3] @ c + T[:3, 3]
        if tip[2] >= top_z:
            raise PlanecalError(
                f"gripper contact depth {bench.gripper.contact_depth_m} m puts "
                "the fingertips above the gripper base"
            )
        out.append([tip, [tip[0], tip[1], top_z]])
    return np.array(out)


class CollisionScene:
    """Clearances of standing postures in the nominal scene (robot, bench gripper, table).

    Args:
        bench: table and gripper geometry (default: the default bench).
    """

    def __init__(self, bench: Bench | None = None):
        self.bench = bench or Bench()
        base_model, base_geom = _robot_geometry()
        self.model = base_model
        self.data = self.model.createData()
        self.geom = pin.GeometryModel()
        for g in base_geom.geometryObjects:
            if not is_replaced_gripper_part(g.name):
                self.geom.addGeometryObject(g.copy())
        for side in ("left", "right"):
            self._add_fingers(side)
        self.geom.addAllCollisionPairs()
        pin.removeCollisionPairs(self.model, self.geom, str(SRDF_PATH))
        self._remove_hand_internal_pairs()
        fixed = [self._add_table(), *(self._add_board(p) for p in self.bench.planes)]
        self._n_self = len(self.geom.collisionPairs)
        robot_ids = [i for i in range(len(self.geom.geometryObjects)) if i not in fixed]
        for fixed_id in fixed:
            for i in robot_ids:
                self.geom.addCollisionPair(pin.CollisionPair(i, fixed_id))
        self._names = [g.name for g in self.geom.geometryObjects]
        pairs = np.array([(cp.first, cp.second) for cp in self.geom.collisionPairs])
        self._first, self._second = pairs[:, 0], pairs[:, 1]
        self._sphere_center, self._sphere_radius = self._bounding_spheres()
        self._pair_radius = self._sphere_radius[self._first] + self._sphere_radius[self._second]
        allowed = {side: set(self._allowed_pairs(side)) for side in ("left", "right")}
        self._table_pairs: dict[str | None, np.ndarray] = {
            side: np.array([k for k in range(self._n_self, len(pairs)) if k not in allowed[side]])
            for side in allowed
        }
        self._table_pairs[None] = np.arange(self._n_self, len(pairs))  # free hands: all pairs
        hands = tuple(p for s in ("left", "right") for p in hand_prefixes(s)) + tuple(
            f"{s}_bench_finger_" for s in ("left", "right")
        )
        self._hand_table_pairs = np.array(
            [
                k
                for k in range(self._n_self, len(pairs))
                if self._names[pairs[k, 0]].startswith(hands)
                or self._names[pairs[k, 1]].startswith(hands)
            ]
        )
        self._self_pairs = np.arange(self._n_self)
        self._gd = pin.GeometryData(self.geom)
        self._lower = np.full(len(pairs), -np.inf)  # each pair's distance bound from coherence
        # (rotations, sphere centres) of the geometries at the last query
        self._last: tuple[np.ndarray, np.ndarray] | None = None
        request = self._gd.distanceRequests[0]
        self._fresh_guess = (
            request.cached_gjk_guess.copy(),
            request.cached_support_func_guess.copy(),
        )

    def _add_fingers(self, side: str) -> None:
        tool = self.model.frames[self.model.getFrameId(get_chain(side).tool_frame)]
        for i, (tip, top) in enumerate(finger_segments_in_tool(side, self.bench)):
            half = 0.5 * (top[2] - tip[2])
            M = tool.placement * pin.SE3(np.eye(3), 0.5 * (tip + top))
            self.geom.addGeometryObject(
                pin.GeometryObject(
                    finger_name(side, i),
                    tool.parentJoint,
                    tool.parentFrame,
                    M,
                    coal.Capsule(self.bench.gripper.fingertip_radius_m, 2 * half),
                )
            )

    def _remove_hand_internal_pairs(self) -> None:
        """The bench fingers are rigidly part of the hand (gripper joint held at 0): drop their
        pairs with the same hand's wrist and gripper bodies."""
        names = [g.name for g in self.geom.geometryObjects]
        for side in ("left", "right"):
            hand = hand_prefixes(side)
            for i in range(3):
                f = names.index(finger_name(side, i))
                for j, n in enumerate(names):
                    if n.startswith(hand):
                        cp = pin.CollisionPair(min(f, j), max(f, j))
                        if self.geom.existCollisionPair(cp):
                            self.geom.removeCollisionPair(cp)

    def _add_table(self) -> int:
        t = self.bench.table
        box = coal.Box(t.size_xy_m[0], t.size_xy_m[1], t.thickness_m)
        M = pin.SE3(np.eye(3), np.array([*t.center_xy_m, t.height_m - t.thickness_m / 2]))
        return self.geom.addGeometryObject(pin.GeometryObject(TABLE_NAME, 0, 0, M, box))

    def _add_board(self, plane) -> int:
        """A further plane's board: a box behind its contact face (its plane frame's z)."""
        T = plane.plane_in_world()
        box = coal.Box(plane.size_m[0], plane.size_m[1], plane.thickness_m)
        M = pin.SE3(T[:3, :3], T[:3, 3] - 0.5 * plane.thickness_m * T[:3, 2])
        return self.geom.addGeometryObject(pin.GeometryObject(plane.name, 0, 0, M, box))

    def _allowed_pairs(self, contact_side: str) -> list[int]:
        """Pair indices of the touching hand's fingertips with the table."""
        allowed = {finger_name(contact_side, i) for i in range(3)}
        return [
            k
            for k, cp in enumerate(self.geom.collisionPairs)
            if k >= self._n_self and {self._names[cp.first], self._names[cp.second]} & allowed
        ]

    def _bounding_spheres(self) -> tuple[np.ndarray, np.ndarray]:
        """Per geometry: centre (in its own frame) [m] and radius [m] of a sphere holding it
        (the sphere around its local bounding box)."""
        centers, radii = [], []
        for g in self.geom.geometryObjects:
            g.geometry.computeLocalAABB()
            centers.append(np.array(g.geometry.aabb_center))
            radii.append(float(g.geometry.aabb_radius))
        return np.array(centers), np.array(radii)

    def _pair_distance(self, k: int) -> float:
        """Exact distance of pair k at the current placements, independent of earlier queries:
        coal warm-starts GJK from the previous query's support points, which moves distances by
        up to ~1e-6 m with the order of queries (measured), so the guesses are reset first."""
        request = self._gd.distanceRequests[int(k)]
        request.cached_gjk_guess, request.cached_support_func_guess = self._fresh_guess
        return float(pin.computeDistance(self.geom, self._gd, int(k)).min_distance)

    def _smallest(
        self, pairs: np.ndarray, bound: np.ndarray, cap: float = np.inf
    ) -> tuple[float, int]:
        """Smallest exact distance over ``pairs`` and its pair, visiting pairs by bound (pairs
        farther than ``cap`` are not computed: ``cap`` is returned when none is nearer)."""
        best, best_k = cap, -1
        near = pairs[bound[pairs] <= cap + BOUND_SLACK_M]  # the others are never visited
        for k in near[np.argsort(bound[near], kind="stable")]:
            if bound[k] > best + BOUND_SLACK_M:
                break
            d = self._lower[k] = self._pair_distance(k)
            if d < best:
                best, best_k = d, int(k)
        return best, best_k

    @property
    def n_pairs(self) -> tuple[int, int]:
        """(robot-robot pairs, robot-table pairs) checked."""
        return self._n_self, len(self.geom.collisionPairs) - self._n_self

    def clearance(
        self,
        q_free_flyer: np.ndarray,
        contact_side: str | None,
        cap_m: float = np.inf,
        hand_cap_m: float | None = None,
        dense: bool = False,
    ) -> Clearance:
        """Smallest self and table distances [m] at a free-flyer configuration; the fingertips
        of ``contact_side`` may touch the table (None: no hand is touching, every pair counts).
        Distances are exact below ``cap_m`` and read ``cap_m`` above it (a cheap threshold
        test: far pairs are never computed). With ``hand_cap_m``, the hands' distance to the
        table too (exact below that cap; only meaningful when no hand touches). ``dense``:
        every pair computed exactly, none skipped by a bound (the reference that the bounds
        are tested against)."""
        side = None if contact_side is None else get_chain(contact_side).side
        pin.updateGeometryPlacements(
            self.model, self.data, self.geom, self._gd, np.asarray(q_free_flyer, dtype=float)
        )
        bound = self._bounds()
        if dense:
            bound = np.full(len(bound), -np.inf)
        self_m, k_self = self._smallest(self._self_pairs, bound, cap_m)
        table_m, k_table = self._smallest(self._table_pairs[side], bound, cap_m)
        if hand_cap_m is None:
            return Clearance(self_m, table_m, self._pair(k_self), self._pair(k_table))
        hand_m, k_hand = self._smallest(self._hand_table_pairs, bound, hand_cap_m)
        return Clearance(
            self_m, table_m, self._pair(k_self), self._pair(k_table), hand_m, self._pair(k_hand)
        )

    def _bounds(self) -> np.ndarray:
        """Lower bound [m] of every pair's distance at the current placements: the larger of
        its bounding spheres' distance and its last exact distance less the motion since."""
        H = np.array([M.homogeneous for M in self._gd.oMg])  # one read per placement
        R = H[:, :3, :3]
        c = self._sphere_center
        centers = (
            R[:, :, 0] * c[:, :1] + R[:, :, 1] * c[:, 1:2] + R[:, :, 2] * c[:, 2:] + H[:, :3, 3]
        )
        first, second = self._first, self._second
        d = centers.take(first, axis=0) - centers.take(second, axis=0)  # take: 3x [first]
        bound = np.sqrt(np.einsum("pi,pi->p", d, d)) - self._pair_radius
        if self._last is not None:
            R0, c0 = self._last
            chord = np.sqrt(np.clip(3.0 - np.einsum("gij,gij->g", R, R0), 0.0, None))
            e = centers - c0
            moved = np.sqrt(np.einsum("gi,gi->g", e, e)) + chord * self._sphere_radius + 1e-9
            self._lower -= moved[first] + moved[second]
            np.maximum(bound, self._lower, out=bound)
        self._last = (R, centers)
        return bound

    def _pair(self, k: int) -> tuple[str, str]:
        if k < 0:
            return "", ""
        cp = self.geom.collisionPairs[k]
        return self._names[cp.first], self._names[cp.second]
