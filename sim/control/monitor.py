"""Safety and truth monitor of a played contact: it ends an episode with a reason.

Some checks use what the robot itself can sense (the feet's centre of pressure from the ankle
F/T sensors); the others are the simulation's supervisor (weld violation, contact forces,
collisions, numerical health) and never feed the controller.
"""

from __future__ import annotations

import mujoco
import numpy as np

from planecal.models import CHAIN_NAMES, TABLE_PLANE
from planecal.sim.config import ContactConfig
from planecal.sim.planning.support import inward_normals
from planecal.sim.vec import cross3
from planecal.sim.world.ground_truth import TableContacts, WeldGauge, sole_wrench, table_contacts
from planecal.sim.world.scene import Scene

SLOW_CHECK_TICKS = 2
"""Control ticks between two checks of the welds and the centre of pressure (16 ms)."""
WARNING_CHECK_TICKS = 25
"""Control ticks between two reads of MuJoCo's warning counters (reading them is slow)."""
MAX_JOINT_SPEED_RAD_S = 50.0
"""Joint speed [rad/s] beyond which the simulation counts as diverged."""


class Abort(Exception):
    """Ends an episode with one of `planecal.sim.control.contact_result.REASONS` (caught by the
    player)."""

    def __init__(self, reason: str, detail: str):
        super().__init__(f"{reason}: {detail}")
        self.reason, self.detail = reason, detail


def centre_of_pressure(
    scene: Scene, feet: list[np.ndarray] | None = None
) -> tuple[np.ndarray, float]:
    """World (x, y) [m] of the feet's net centre of pressure and the net vertical force [N].

    Args:
        scene: the simulation (ankle F/T sensors read after a step).
        feet: the two standing sole placements (4x4), if already at hand.
    """
    F, M = np.zeros(3), np.zeros(3)
    for side, T in zip(CHAIN_NAMES, feet or [scene.bench.foot_in_world(s) for s in CHAIN_NAMES]):
        f, m = sole_wrench(scene, side)
        fw = T[:3, :3] @ f
        F += fw
        M += cross3(T[:3, 3], fw) + T[:3, :3] @ m
    if F[2] <= 1e-6:
        return np.full(2, np.nan), float(F[2])
    return np.array([-M[1] / F[2], M[0] / F[2]]), float(F[2])


def _planes(names: tuple[str, ...]) -> str:
    """What the hand hit: the table, a board by name, or both joined by "and"."""
    said = ["the table" if n == "table" else f"board {n!r}" for n in names]
    return " and ".join(said) or "the table"


class Monitor:
    """Checks one hand's episode after every control tick.

    Args:
        scene: the simulation.
        side: the hand in contact.
        options: the bounds.
        support: (k, 2) support polygon of the feet in the world [m] (CCW).
        plane: the contact plane the hand touches (the table, or a further plane's board;
            its fingertips on any other plane are a collision).
    """

    def __init__(
        self,
        scene: Scene,
        side: str,
        options: ContactConfig,
        support: np.ndarray,
        plane: str = TABLE_PLANE,
    ):
        self.scene, self.side, self.o = scene, side, options
        self.plane = plane
        self.support = support
        self._normals = inward_normals(support)
        self._offsets = np.sum(self._normals * support, axis=1)
        self._feet = [scene.bench.foot_in_world(s_) for s_ in CHAIN_NAMES]

        self._warnings = self._warning_count()
        self._weld = WeldGauge(scene)
        self._ticks = 0
        self.peak_force_n = 0.0
        self.max_weld = (0.0, 0.0)
        self.min_balance_m = np.inf
        touching, depth, force, edge = (
            np.zeros(3, bool),
            np.zeros(3),
            np.zeros(3),
            np.zeros(3, bool),
        )
        for a in (touching, depth, force, edge):
            a.setflags(write=False)  # shared by every contact-free step
        self.contacts = self._no_contact = TableContacts(touching, depth, force, 0.0, on_edge=edge)
        self.period_force_n = 0.0
        self._force_sum, self._samples = 0.0, 0

    def _warning_count(self) -> int:
        return int(self.scene.data.warning.number.sum())

    def check_warnings(self) -> None:
        """Any MuJoCo warning since the episode began counts as instability."""
        if self._warning_count() != self._warnings:
            names = [
                mujoco.mjtWarning(i).name for i, w in enumerate(self.scene.data.warning) if w.number
            ]
            raise Abort("unstable", f"MuJoCo warnings {names} at t={self.scene.data.time:.3f} s")

    def sample_contacts(self) -> None:
        """Read the table contacts after one physics step (collisions end the episode; the
        fingertip force is averaged over the control period: a 2 ms impact impulse of a
        rigid contact is not a force the bench sustains)."""
        if self.scene.data.ncon == 0:  # most steps: nothing to read (what table_contacts says)
            self.contacts = self._no_contact
            self._samples += 1
            return
        self.contacts = c = table_contacts(self.scene, self.side, self.plane)
        self._force_sum += float(c.normal_force_n.sum())
        self._samples += 1
        if c.other_n > 0.5:
            raise Abort(
                "collision",
                f"{c.other_n:.1f} N of {_planes(c.other_planes)} on {', '.join(c.other_bodies)}",
            )
        if c.self_collision is not None:
            raise Abort("collision", "self-collision of {} and {}".format(*c.self_collision))

    def check(self) -> None:
        """Raise `Abort` on the first violated bound (after a control period)."""
        d, o = self.scene.data, self.o
        qvel = d.qvel
        if (
            not (np.isfinite(d.qpos).all() and np.isfinite(qvel).all())
            or np.abs(qvel[6:]).max() > MAX_JOINT_SPEED_RAD_S
        ):
            raise Abort("unstable", f"non-finite or fast state at t={d.time:.3f} s")
        self._ticks += 1
        if self._ticks % WARNING_CHECK_TICKS == 0:
            self.check_warnings()
        self.period_force_n = total = self._force_sum / max(self._samples, 1)
        self._force_sum, self._samples = 0.0, 0
        self.peak_force_n = max(self.peak_force_n, total)
        if total > o.max_force_n:
            raise Abort(
                "excessive_force",
                f"normal force {total:.1f} N > {o.max_force_n} N (mean over a control period)",
            )
        if self._ticks % SLOW_CHECK_TICKS:
            return
        lin, ang = self._weld()
        self.max_weld = (max(self.max_weld[0], lin), max(self.max_weld[1], ang))
        if lin > o.max_weld_violation_m or ang > o.max_weld_violation_rad:
            raise Abort(
                "weld_violation", f"sole moved {1e3 * lin:.3f} mm / {np.degrees(ang):.4f} deg"
            )
        cop, fz = centre_of_pressure(self.scene, self._feet)
        margin = (
            float((self._normals @ cop - self._offsets).min())
            if np.isfinite(cop).all()
            else -np.inf
        )
        self.min_balance_m = min(self.min_balance_m, margin)
        if margin < o.min_balance_margin_m:
            raise Abort(
                "balance_violation",
                f"centre of pressure {np.round(cop, 3)} m is "
                f"{1e3 * margin:.1f} mm inside the support polygon",
            )
