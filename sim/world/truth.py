"""The injected geometric errors, applied to a MuJoCo spec: this is what makes the robot "true".

With ``fusestatic`` off, every MuJoCo body frame is the URDF link frame and its ``pos``/``quat``
is the URDF ``<origin>`` of the joint that carries it, so a placement error
``M <- M * SE3(exp3(phi), p)`` (`planecal.models.lie.placement_error`) is a right-multiplication of
the
child body's local pose. The table and the contact frames get their own errors the same way as
in `planecal.calib` (``tilt_error`` right-multiplied on the nominal frames).
"""

from __future__ import annotations

import functools
import xml.etree.ElementTree as ET

import mujoco
import numpy as np

from planecal.core.errors import PlanecalError
from planecal.models import Bench, BenchPlane, get_chain
from planecal.models.geometric_errors import GeometricErrors
from planecal.models.lie import placement_error, tilt_error, transform
from planecal.models.parameters import plane_prefix
from planecal.models.talos import URDF_PATH


@functools.cache
def urdf_child_links() -> dict[str, str]:
    """URDF joint name -> child link name (= MuJoCo body name) for every joint of TALOS."""
    root = ET.parse(URDF_PATH).getroot()
    return {j.attrib["name"]: _child_link(j) for j in root.iter("joint") if j.get("type")}


def _child_link(joint: ET.Element) -> str:
    child = joint.find("child")
    if child is None:
        raise PlanecalError(f"URDF joint {joint.get('name')!r} has no <child>")
    return child.attrib["link"]


def pose_to_matrix(pos: np.ndarray, quat_wxyz: np.ndarray) -> np.ndarray:
    """4x4 transform of a MuJoCo position and wxyz quaternion."""
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, np.asarray(quat_wxyz, dtype=float) / np.linalg.norm(quat_wxyz))
    return transform(R.reshape(3, 3), pos)


def matrix_to_pose(T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """MuJoCo position and wxyz quaternion of a 4x4 transform."""
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(T[:3, :3]).ravel())
    return T[:3, 3].copy(), q


def apply_placement_errors(spec: mujoco.MjSpec, errors: GeometricErrors) -> list[str]:
    """Right-multiply each erroneous URDF joint origin onto its child body; returns the bodies."""
    children = urdf_child_links()
    changed = []
    for joint in errors.placement_joints():
        if joint not in children:
            raise PlanecalError(f"the URDF has no joint {joint!r} to apply its error to")
        body = spec.body(children[joint])
        if body is None:
            raise PlanecalError(
                f"the MuJoCo spec has no body {children[joint]!r} "
                f"(child of {joint!r}); is fusestatic off?"
            )
        T = pose_to_matrix(body.pos, body.quat) @ placement_error(errors.placement(joint))
        body.pos, body.quat = matrix_to_pose(T)
        changed.append(body.name)
    return changed


def true_plane_in_world(bench: Bench, errors: GeometricErrors) -> np.ndarray:
    """4x4 true table-plane frame: nominal plane with the (shared) plane error of the left chain.

    There is one table: the errors must have left_plane = right_plane (``shared_table=True``),
    or only one of them set.
    """
    left, right = errors.plane_terms("left_plane"), errors.plane_terms("right_plane")
    if left.any() and right.any() and not np.allclose(left, right, rtol=0, atol=1e-15):
        raise PlanecalError(
            "left_plane and right_plane errors differ: the simulation has one "
            "table; sample the errors with shared_table=True"
        )
    terms = left if left.any() else right
    return bench.table.plane_in_world() @ tilt_error(*terms)


def true_further_plane_in_world(plane: BenchPlane, errors: GeometricErrors) -> np.ndarray:
    """4x4 true frame of a further plane of the bench: its nominal frame with its (shared)
    ``<side>_plane_<name>`` error; one board, so both chains' errors must agree, as the table's."""
    left = errors.plane_terms(plane_prefix("left", plane.name))
    right = errors.plane_terms(plane_prefix("right", plane.name))
    if left.any() and right.any() and not np.allclose(left, right, rtol=0, atol=1e-15):
        raise PlanecalError(
            f"left and right errors of plane {plane.name!r} differ: the simulation has one "
            "board; sample the errors with GeometricErrors.sample(planes=...)"
        )
    terms = left if left.any() else right
    return plane.plane_in_world() @ tilt_error(*terms)


def true_contact_in_tool(bench: Bench, errors: GeometricErrors, side: str) -> np.ndarray:
    """4x4 true contact frame in ``wrist_<side>_ft_tool_link`` (with its z/roll/pitch error)."""
    chain = get_chain(side)
    return bench.contact_in_tool(side) @ tilt_error(*errors.plane_terms(chain.contact_prefix))
