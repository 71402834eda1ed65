"""The MuJoCo scene: the true (error-injected) TALOS, the floor, the table, the bench's further
planes (walls, panels) and the gripper.

Built with MjSpec from ``talos_reduced.urdf`` with static fusing off, so that the soles, the
wrist F/T links and the tool frames survive as bodies whose frames equal Pinocchio's. Both soles
are welded flat at the bench's standing placements, every revolute joint has a position servo,
each wrist has a 6-axis F/T sensor, and each hand carries the rigid three-finger calibration
gripper: three steel spheres around the (true) contact frame. The URDF gripper meshes reach
below the fingertips (`planecal.sim.world.geometry.stock_gripper_clearance_m`), so they keep their
mass but
lose their collisions: the calibration gripper replaces them.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass, field

import mujoco
import numpy as np

from planecal.core.errors import PlanecalError
from planecal.models import (
    CHAIN_NAMES,
    TABLE_PLANE,
    Bench,
    BenchPlane,
    disabled_collision_pairs,
    get_chain,
    urdf_text,
)
from planecal.models.geometric_errors import GeometricErrors
from planecal.models.lie import inverse
from planecal.sim.config import SceneConfig
from planecal.sim.world.hip_flex import add_hip_flex, is_hip_flex_joint
from planecal.sim.world.joint_compliance import add_joint_compliance, is_elastic_joint
from planecal.sim.world.truth import (
    apply_placement_errors,
    matrix_to_pose,
    true_contact_in_tool,
    true_further_plane_in_world,
    true_plane_in_world,
)

FLOOR, TABLE = "floor", "table_top"
EXTRA_EXCLUDES = (("leg_left_3_link", "leg_right_3_link"),)
"""Body pairs excluded beyond the SRDF's. MuJoCo collides meshes through their convex hulls,
and the two thigh hulls overlap by millimetres in reaching postures where the real meshes are
6 mm or more apart (checked with coal on the URDF meshes); their contact made the legs chatter
at 95 Hz."""


def fingertip_name(side: str, i: int) -> str:
    """Name of fingertip ``i`` of ``side``'s gripper in the MuJoCo scene."""
    return f"{side}_fingertip_{i}"


def _load_spec(keep_visual: bool) -> mujoco.MjSpec:
    discard = str(not keep_visual).lower()
    compiler = (
        f'<mujoco><compiler fusestatic="false" discardvisual="{discard}"'
        ' balanceinertia="true"/></mujoco>'
    )
    xml = re.sub(r"(<robot[^>]*>)", r"\1" + compiler, urdf_text(), count=1)
    return mujoco.MjSpec.from_string(xml)


def _add_gripper(
    spec: mujoco.MjSpec, bench: Bench, truth: GeometricErrors, side: str, o: SceneConfig
) -> None:
    """Contact-frame site and the three fingertip spheres on the tool body (the rods that hold
    them are geometry only: `planecal.sim.world.geometry.calibration_tool_mesh`)."""
    chain = get_chain(side)
    tool = spec.body(chain.tool_frame)
    T_tc = true_contact_in_tool(bench, truth, side)
    pos, quat = matrix_to_pose(T_tc)
    tool.add_site(name=chain.contact_frame, pos=pos, quat=quat, size=[0.004, 0, 0])
    g = bench.gripper
    for i, c in enumerate(g.fingertip_centers_in_contact()):
        p = T_tc[:3, :3] @ c + T_tc[:3, 3]
        tool.add_geom(
            name=fingertip_name(side, i),
            type=mujoco.mjtGeom.mjGEOM_SPHERE,
            size=[g.fingertip_radius_m, 0, 0],
            pos=p,
            condim=3,
            priority=1,
            friction=[o.friction, 0.005, 0.0001],
            solref=[o.contact_solref_s, 1.0],
            solimp=[0.95, 0.99, o.contact_solimp_width_m, 0.5, 2.0],
            rgba=[0.75, 0.75, 0.8, 1],
        )
    spec.body(chain.flange_frame).add_site(name=f"{side}_ft")
    spec.body(chain.foot_frame).add_site(name=f"{side}_ankle_ft")
    for site in (f"{side}_ft", f"{side}_ankle_ft"):
        for kind in ("force", "torque"):
            spec.add_sensor(
                name=f"{site}_{kind}",
                objtype=mujoco.mjtObj.mjOBJ_SITE,
                objname=site,
                type=getattr(mujoco.mjtSensor, f"mjSENS_{kind.upper()}"),
            )


def _add_world(spec: mujoco.MjSpec, bench: Bench, truth: GeometricErrors, o: SceneConfig):
    spec.worldbody.add_geom(
        name=FLOOR, type=mujoco.mjtGeom.mjGEOM_PLANE, size=[3, 3, 0.1], rgba=[0.8, 0.8, 0.8, 1]
    )
    t = bench.table
    _add_board(
        spec,
        "table",
        TABLE,
        "table_plane",
        true_plane_in_world(bench, truth),
        t.size_xy_m,
        t.thickness_m,
        o,
        [0.55, 0.4, 0.3, 1],
    )


def _add_board(
    spec: mujoco.MjSpec,
    body_name: str,
    geom_name: str,
    site_name: str,
    T_world_plane: np.ndarray,
    size_xy_m: Sequence[float],
    thickness_m: float,
    o: SceneConfig,
    rgba: list[float],
) -> None:
    """A plane as a board: a body at the plane frame ``T_world_plane`` (z out of its contact
    face), a box behind the face with the table's contact settings, a site on the face."""
    pos, quat = matrix_to_pose(T_world_plane)
    body = spec.worldbody.add_body(name=body_name, pos=pos, quat=quat)
    on = 1 if o.table_collision else 0
    body.add_geom(
        name=geom_name,
        type=mujoco.mjtGeom.mjGEOM_BOX,
        pos=[0, 0, -thickness_m / 2],
        size=[size_xy_m[0] / 2, size_xy_m[1] / 2, thickness_m / 2],
        contype=on,
        conaffinity=on,
        friction=[o.friction, 0.005, 0.0001],
        solref=[o.contact_solref_s, 1.0],
        solimp=[0.95, 0.99, o.contact_solimp_width_m, 0.5, 2.0],
        rgba=rgba,
    )
    body.add_site(name=site_name, size=[0.01, 0, 0])


def plane_body_name(plane: str) -> str:
    """Name of a further plane's body and geom in the MuJoCo scene (its site: ``<name>_face``)."""
    return f"plane_{plane}"


def _add_planes(
    spec: mujoco.MjSpec, planes: Sequence[BenchPlane], truth: GeometricErrors, o: SceneConfig
) -> None:
    """Each further plane as a board: a box behind its contact face at its TRUE pose (the body
    frame is the true plane frame, z out of the face), colliding as the table does."""
    for p in planes:
        name = plane_body_name(p.name)
        _add_board(
            spec,
            name,
            name,
            f"{name}_face",
            true_further_plane_in_world(p, truth),
            p.size_m,
            p.thickness_m,
            o,
            [0.45, 0.5, 0.6, 1],
        )


def _add_robot_io(spec: mujoco.MjSpec, o: SceneConfig) -> list[str]:
    """Servos and encoders on every hinge but the passive hip ones; returns the hinge names in
    document order."""
    names = []
    for j in spec.joints:
        if (
            j.type != mujoco.mjtJoint.mjJNT_HINGE
            or is_hip_flex_joint(j.name)
            or is_elastic_joint(j.name)
        ):
            continue
        kp, kv, arm = o.servos.for_joint(j.name)
        j.armature = arm
        spec.add_sensor(
            name=f"enc_{j.name}",
            type=mujoco.mjtSensor.mjSENS_JOINTPOS,
            objtype=mujoco.mjtObj.mjOBJ_JOINT,
            objname=j.name,
        )
        act = spec.add_actuator(name=j.name, target=j.name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.set_to_position(kp=kp, kv=kv)
        names.append(j.name)
    return names


def _add_constraints(spec: mujoco.MjSpec, o: SceneConfig) -> None:
    bodies = {b.name for b in spec.bodies}
    for a, b in (*disabled_collision_pairs(), *EXTRA_EXCLUDES):
        if a in bodies and b in bodies:
            spec.add_exclude(bodyname1=a, bodyname2=b)
    for side in CHAIN_NAMES:
        chain = get_chain(side)
        spec.add_exclude(bodyname1="world", bodyname2=chain.leg_joints[-1].replace("joint", "link"))
        d = o.weld_impedance
        spec.add_equality(
            name=f"{side}_foot_weld",
            type=mujoco.mjtEq.mjEQ_WELD,
            objtype=mujoco.mjtObj.mjOBJ_BODY,
            name1=chain.foot_frame,
            name2="world",
            solref=[o.weld_solref_s, 1.0],
            solimp=[d, d, 0.001, 0.5, 2.0],
        )


@dataclass
class Scene:
    """A compiled scene and the indices the controller and the ground truth need.

    Attributes:
        model, data: MuJoCo model and state.
        truth: the injected errors (the calibration's unknowns).
        bench: nominal table, gripper and standing feet.
        options: the physics knobs.
        joint_names: the 32 revolute joints in MuJoCo order (= ``ctrl`` and encoder order).
        T_world_plane: 4x4 true table-plane frame.
        hip_flex_joints: the passive hip joints (`planecal.sim.world.hip_flex`; none with rigid
            hips): in ``qpos``, without servo or encoder.
        rng: the encoder noise stream, seeded with ``options.encoders.seed`` (a campaign
            replaces it with its own).
    """

    model: mujoco.MjModel
    data: mujoco.MjData
    truth: GeometricErrors
    bench: Bench
    options: SceneConfig
    joint_names: tuple[str, ...]
    T_world_plane: np.ndarray
    hip_flex_joints: tuple[str, ...] = ()
    rng: np.random.Generator = field(init=False, repr=False)
    elastic_joints: tuple[str, ...] = ()
    """The passive series hinges of the compliant joints (`planecal.sim.world.joint_compliance`;
    none when rigid): in ``qpos``, without servo or encoder."""
    T_world_planes: dict[str, np.ndarray] = field(default_factory=dict)
    """The bench's further planes (none: the table alone): name -> 4x4 true plane frame."""

    def __post_init__(self):
        m = self.model
        self.qpos_adr = np.array([m.joint(n).qposadr[0] for n in self.joint_names])
        self.dof_adr = np.array([m.joint(n).dofadr[0] for n in self.joint_names])
        self.enc_adr = np.array([m.sensor(f"enc_{n}").adr[0] for n in self.joint_names])
        self.index = {n: i for i, n in enumerate(self.joint_names)}
        self.table_geom = m.geom(TABLE).id
        self.plane_geoms = {
            TABLE_PLANE: self.table_geom,
            **{n: m.geom(plane_body_name(n)).id for n in self.T_world_planes},
        }
        """Contact plane name -> its geom id (the table's top, each further plane's board)."""
        self.plane_of_geom = {g: n for n, g in self.plane_geoms.items()}
        self.fixed_geoms = frozenset(self.plane_of_geom)
        """Ids of the geoms of every contact plane (what a hand may push on)."""
        self.fingertips = {
            s: np.array([m.geom(fingertip_name(s, i)).id for i in range(3)]) for s in CHAIN_NAMES
        }
        self.hand_bodies = {
            s: _subtree(m, m.body(get_chain(s).flange_frame).id) for s in CHAIN_NAMES
        }
        self.robot_bodies = frozenset(_subtree(m, m.body("base_link").id).tolist())
        self.robot_geoms = frozenset(
            np.flatnonzero(np.isin(m.geom_bodyid, list(self.robot_bodies))).tolist()
        )
        """Ids of the robot's geoms."""
        self.tip_of_geom = {
            s: {int(g): i for i, g in enumerate(self.fingertips[s])} for s in CHAIN_NAMES
        }
        """Per hand, fingertip geom id -> fingertip index."""
        self.contact_sites = {s: m.site(get_chain(s).contact_frame).id for s in CHAIN_NAMES}
        self._sensor_slices: dict[str, slice] = {}  # name lookups cost more than the read
        self.rng = np.random.default_rng(self.options.encoders.seed)
        self.ft_rng = np.random.default_rng([self.options.ankle_ft.seed, 1])
        """The ankle F/T noise stream (apart from the encoders')."""

    def sensor(self, name: str) -> np.ndarray:
        """View of one sensor's current reading (``data.sensordata``)."""
        sl = self._sensor_slices.get(name)
        if sl is None:
            s = self.model.sensor(name)
            sl = self._sensor_slices[name] = slice(s.adr[0], s.adr[0] + s.dim[0])
        return self.data.sensordata[sl]

    def plane_frame(self, plane: str = TABLE_PLANE) -> np.ndarray:
        """4x4 TRUE frame of contact plane ``plane`` in the world (z out of its face)."""
        if plane == TABLE_PLANE:
            return self.T_world_plane
        if plane not in self.T_world_planes:
            valid = ", ".join(self.plane_geoms)
            raise PlanecalError(f"the scene has no plane {plane!r}; valid: {valid}")
        return self.T_world_planes[plane]

    def set_table_collision(self, on: bool) -> None:
        """Switch the collisions of the table and the further planes' boards (off: pure
        position checks through them)."""
        for g in self.plane_geoms.values():
            self.model.geom_contype[g] = int(on)
            self.model.geom_conaffinity[g] = int(on)

    def reset_welds(self) -> None:
        """Put each weld's reference at the bench's standing sole placement."""
        m = self.model
        for side in CHAIN_NAMES:
            eq = m.equality(f"{side}_foot_weld").id
            pos, quat = matrix_to_pose(inverse(self.bench.foot_in_world(side)))
            m.eq_data[eq, 0:3] = 0.0
            m.eq_data[eq, 3:6] = pos
            m.eq_data[eq, 6:10] = quat
            m.eq_data[eq, 10] = 1.0


def _disable_stock_grippers(m: mujoco.MjModel) -> None:
    """The URDF gripper keeps its mass and shape but collides with nothing (after compiling:
    ``discardvisual`` would drop geoms that never collide)."""
    for g in range(m.ngeom):
        if m.body(m.geom_bodyid[g]).name.startswith("gripper_"):
            m.geom_contype[g], m.geom_conaffinity[g] = 0, 0


def _subtree(m: mujoco.MjModel, root: int) -> np.ndarray:
    ids = [b for b in range(m.nbody) if _is_below(m, b, root)]
    return np.array(ids)


def _is_below(m: mujoco.MjModel, b: int, root: int) -> bool:
    while b > 0:
        if b == root:
            return True
        b = m.body_parentid[b]
    return False


def build_scene(
    truth: GeometricErrors | None = None,
    bench: Bench | None = None,
    options: SceneConfig | None = None,
    planes: Sequence[BenchPlane] | None = None,
) -> Scene:
    """Compile the scene of the true robot on the bench (the state is not initialised yet:
    call `planecal.sim.stand` to put the robot at a posture and settle it). ``planes``: the
    bench's further planes, each a board at its true pose (default: ``bench.planes``; none:
    the table alone)."""
    truth = truth or GeometricErrors.zero()
    bench = bench or Bench()
    planes = bench.planes if planes is None else planes
    o = options or SceneConfig()
    spec = _load_spec(o.keep_visual)
    spec.option.timestep = o.timestep_s
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    apply_placement_errors(spec, truth)
    spec.body("base_link").add_freejoint(name="root")
    for side in CHAIN_NAMES:
        _add_gripper(spec, bench, truth, side, o)
    _add_world(spec, bench, truth, o)
    _add_planes(spec, planes, truth, o)
    flex: tuple[str, ...] = ()
    if o.hip_flex_stiffness_nm_per_rad > 0:
        flex = add_hip_flex(spec, o.hip_flex_stiffness_nm_per_rad, o.hip_flex_axes)
    elastic = add_joint_compliance(spec, o.joint_compliance()) if o.joint_compliance() else ()
    names = _add_robot_io(spec, o)
    _add_constraints(spec, o)
    model = spec.compile()
    _disable_stock_grippers(model)
    model.dof_frictionloss[:] *= o.joint_friction_scale
    scene = Scene(
        model,
        mujoco.MjData(model),
        truth,
        bench,
        o,
        tuple(names),
        true_plane_in_world(bench, truth),
        flex,
        elastic_joints=elastic,
        T_world_planes={p.name: true_further_plane_in_world(p, truth) for p in planes},
    )
    scene.reset_welds()
    return scene
