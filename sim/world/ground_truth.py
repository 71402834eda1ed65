"""What really happens in the simulation: things the controller and the calibration never see.

The true contact frame against the true table plane, which fingertips touch and how deep,
contact forces, weld violations and sole centres of pressure, all read from MuJoCo's state.
"""

from __future__ import annotations

from typing import NamedTuple

import mujoco
import numpy as np

from planecal.models import CHAIN_NAMES, TABLE_PLANE, get_chain
from planecal.models.lie import inverse, transform, z_roll_pitch
from planecal.sim.vec import norm
from planecal.sim.world.scene import Scene

EDGE_COSINE = 0.9999
"""A fingertip contact whose normal is further than 0.8 deg from the table's is on an edge."""


class TableContacts(NamedTuple):
    """Contacts between one hand and the table at one instant."""

    touching: np.ndarray
    """(3,) bool: fingertip i touches the table."""
    penetration_m: np.ndarray
    """(3,) penetration depth [m] of each fingertip (0 when apart)."""
    normal_force_n: np.ndarray
    """(3,) normal force [N] on each fingertip."""
    other_n: float
    """Normal force [N] on any other robot geom touching the table (a collision)."""
    other_bodies: tuple[str, ...] = ()
    """Names of those other robot bodies."""
    self_collision: tuple[str, str] | None = None
    """A pair of robot bodies in contact with each other, if any."""
    on_edge: np.ndarray | None = None
    """(3,) bool: fingertip i touches an edge of the table top, not the top itself."""
    other_planes: tuple[str, ...] = ()
    """The planes ("table", a board's name) those other robot bodies touch."""

    @property
    def on_top(self) -> np.ndarray:
        """(3,) bool: fingertip i touches the table top itself (not one of its edges)."""
        return self.touching.copy() if self.on_edge is None else self.touching & ~self.on_edge


def site_pose(scene: Scene, site: str) -> np.ndarray:
    """4x4 world pose of a site (after ``mj_kinematics``)."""
    s = scene.model.site(site).id
    return transform(scene.data.site_xmat[s].reshape(3, 3), scene.data.site_xpos[s])


def body_pose(scene: Scene, body: str) -> np.ndarray:
    """4x4 true pose of ``body`` in the world frame."""
    b = scene.model.body(body).id
    return transform(scene.data.xmat[b].reshape(3, 3), scene.data.xpos[b])


def contact_in_plane(scene: Scene, side: str, plane: str = TABLE_PLANE) -> np.ndarray:
    """4x4 true contact frame of ``side`` in the true frame of contact plane ``plane``."""
    return inverse(scene.plane_frame(plane)) @ site_pose(scene, get_chain(side).contact_frame)


def contact_z_roll_pitch(scene: Scene, side: str, plane: str = TABLE_PLANE) -> np.ndarray:
    """True (z [m], roll [rad], pitch [rad]) of the contact frame in the plane frame: the
    quantities the calibration model predicts to be zero at a 3-point contact."""
    return z_roll_pitch(contact_in_plane(scene, side, plane))


def normal_distance_m(scene: Scene, side: str, plane: str = TABLE_PLANE) -> float:
    """True height [m] of the contact frame's origin above the true plane ``plane``."""
    s = scene.contact_sites[get_chain(side).side]
    P = scene.plane_frame(plane)
    return float(P[:3, 2] @ (scene.data.site_xpos[s] - P[:3, 3]))


def table_contacts(scene: Scene, side: str, plane: str = TABLE_PLANE) -> TableContacts:
    """Which fingertips of ``side`` touch contact plane ``plane`` (the table, or a further
    plane's board), how deep, and with what force; other robot parts on any plane of the
    bench (the fingertips on another plane than ``plane`` count so too), and robot parts
    touching each other.

    Called after every physics step: the geom tests use the scene's precomputed index arrays
    and only the planes' contacts go through ``mj_contactForce``."""
    m, d = scene.model, scene.data
    touching, edge = np.zeros(3, dtype=bool), np.zeros(3, dtype=bool)
    depth, force = np.zeros(3), np.zeros(3)
    other, bodies, pair, hit = 0.0, set(), None, set()
    if d.ncon == 0:
        return TableContacts(touching, depth, force, other, (), None, edge)
    con = d.contact
    fixed, tip_of, robot = scene.fixed_geoms, scene.tip_of_geom[side], scene.robot_geoms
    target, normal = scene.plane_geoms[plane], scene.plane_frame(plane)[:3, 2]
    f6 = np.zeros(6)
    for k, (g0, g1) in enumerate(con.geom.tolist()):  # a few contacts: plain Python is fastest
        if g0 not in fixed and g1 not in fixed:
            if pair is None and g0 in robot and g1 in robot:
                pair = (m.body(m.geom_bodyid[g0]).name, m.body(m.geom_bodyid[g1]).name)
            continue
        on, g = (g0, g1) if g0 in fixed else (g1, g0)
        mujoco.mj_contactForce(m, d, k, f6)
        i = tip_of.get(g) if on == target else None
        if i is not None:
            dist = con.dist[k]
            touching[i] = touching[i] or dist < 0 or f6[0] > 0
            depth[i] = max(depth[i], -dist)
            force[i] += f6[0]
            edge[i] |= abs(con.frame[k, :3] @ normal) < EDGE_COSINE
        elif g in robot:
            other += f6[0]
            bodies.add(m.body(m.geom_bodyid[g]).name)
            hit.add(scene.plane_of_geom[on])
    return TableContacts(
        touching, depth, force, other, tuple(sorted(bodies)), pair, edge, tuple(sorted(hit))
    )


class WeldGauge:
    """Largest sole displacement [m] and rotation [rad] from the standing placements (the
    targets are read once, as contiguous position and flat rotation arrays, so that the check
    is cheap enough for every control tick)."""

    def __init__(self, scene: Scene):
        self.scene = scene
        self.bodies = [scene.model.body(get_chain(s).foot_frame).id for s in CHAIN_NAMES]
        self.targets = [scene.bench.foot_in_world(s) for s in CHAIN_NAMES]
        self._p = [T[:3, 3].copy() for T in self.targets]
        self._R_flat = [T[:3, :3].ravel() for T in self.targets]  # xmat's row-major order

    def __call__(self) -> tuple[float, float]:
        """Largest sole displacement [m] and rotation [rad] at the current state."""
        d = self.scene.data
        xpos, xmat = d.xpos, d.xmat
        lin, ang = 0.0, 0.0
        for b, p, R in zip(self.bodies, self._p, self._R_flat):
            lin = max(lin, norm(xpos[b] - p))
            c = (float((R * xmat[b]).sum()) - 1.0) / 2.0  # trace(R_target^T R)
            ang = max(ang, float(np.arccos(min(1.0, max(-1.0, c)))))
        return lin, ang


def weld_violation(scene: Scene) -> tuple[float, float]:
    """Largest sole displacement [m] and rotation [rad] from the standing placements."""
    return WeldGauge(scene)()


def sole_wrench(scene: Scene, side: str) -> tuple[np.ndarray, np.ndarray]:
    """Ground reaction on the sole (force [N], moment [N m] about the sole origin, sole frame).

    The ankle sensor reads the wrench of ``leg_<side>_6_link`` on the sole; the ground's is
    its opposite (the sole itself weighs 10 g).
    """
    return -scene.sensor(f"{side}_ankle_ft_force").copy(), -scene.sensor(
        f"{side}_ankle_ft_torque"
    ).copy()
