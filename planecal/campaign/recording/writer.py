"""The campaign's Rerun recording, ``recording.rrd``: every stage of a finished campaign folder.

It reads the folder only, through `planecal.campaign.folder.CampaignFolder` (report.json,
stages/, the three URDFs, pool/, contacts/, figures/, identification.npz, validation/), so any
finished campaign can be recorded again. Open it with
``rerun DIR/recording.rrd``. Timelines (see `TIMELINES`):

    candidate           pool row of each logged candidate (nominal robot, pool base pose)
    selected            the selected postures, left chain then right, in ranking order
    sim_time            every contact one after the other, in play order [s]: the true robot
                        moved by the encoder samples
    contact_time        each contact's own simulated time [s]: the series of all contacts overlaid
    contact             play order: each contact's outcome, and the three robots at its recorded
                        posture (where each model believes the hand is, from the same encoders)
    k, weight_rank, detmax_exchange   the IROC curves (`recording_curves`)
    lm_iteration, base_parameter      the identification
    validation_posture                the validation errors per posture and model

Where a robot is not moved (e.g. the truth on the candidate timeline) it stands at half-sitting.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import rerun as rr

from planecal.calib import GeometricErrors
from planecal.calib.design.pool import Pool
from planecal.campaign.folder import CampaignFolder
from planecal.campaign.recording.blueprint import campaign_blueprint
from planecal.campaign.recording.contacts import ContactLog
from planecal.campaign.recording.curves import (
    log_identification,
    log_selection_curves,
    log_summary,
    log_validation,
)
from planecal.campaign.recording.marks import ContactMarks
from planecal.campaign.recording.rerun_log import Recording
from planecal.campaign.standing_base import StandingBase
from planecal.config import BenchConfig
from planecal.models import CHAIN_NAMES, Bench, BenchPlane, half_sitting
from planecal.sim.world.geometry import ROD_RADIUS_M, ROD_TOP_BELOW_TOOL_M

ROBOTS = {
    "truth": ("visual", None),
    "nominal": ("collision", (0.85, 0.35, 0.3, 1.0)),
    "calibrated": ("collision", (0.3, 0.75, 0.4, 1.0)),
}
"""The three robots, each from its URDF in the campaign folder (``<label>.urdf``): which
meshes show it and its colour. The true robot has the detailed meshes; the two beliefs the
light collision ones (a sixth of the size), coloured, so that they stand out beside it."""
TIMELINES = {
    "candidate": "sequence",
    "selected": "sequence",
    "sim_time": "duration",
    "contact_time": "duration",
    "contact": "sequence",
    "k": "sequence",
    "weight_rank": "sequence",
    "detmax_exchange": "sequence",
    "lm_iteration": "sequence",
    "base_parameter": "sequence",
    "validation_posture": "sequence",
}
REST_INDEX = -1
"""Index (sequence, or [s]) of the half-sitting rows on every timeline, before any data."""
MOTION_PERIOD_S = 0.05
"""Robot motion during the contacts is decimated to one posture per this period [s] (20 Hz:
25 Hz made the `paper` recording 2 MB larger for 112 contacts, over the 28 MB it must stay
under)..."""
MOTION_TOL_RAD, MOTION_TOL_M = 0.002, 0.0005
"""...and a joint (the base) is logged only where it moved by more than this [rad] ([m])."""
CONTACT_GAP_S = 0.5
"""Pause [s] between two contacts on the sim_time timeline."""
SIDE_COLORS = {"left": (40, 120, 220), "right": (220, 90, 40)}


def write_recording(
    out_dir: str | Path, candidates_logged: int = 300, step_bytes: dict[str, int] | None = None
) -> Path:
    """Write ``out_dir/recording.rrd`` (atomically) from the finished campaign in ``out_dir``.

    Args:
        out_dir: a campaign folder with its report.json.
        candidates_logged: at most this many pool candidates on the candidate timeline
            (evenly spread over the pool).
        step_bytes: if given, filled with the bytes each logging step added to the file
            (bench, robots, candidates, selected, contacts, selection, identification,
            validation, summary, blueprint), the stream flushed after each.

    Returns:
        The path of the recording.
    """
    root = Path(out_dir)
    folder = CampaignFolder(root)
    report = folder.require(folder.report(), "report.json (a finished campaign has one)")
    tables = report["scenario"]["tables"]
    bench_table: dict[str, Any] = {
        k: tuple(v) if isinstance(v, list) else v for k, v in tables["bench"].items()
    }
    bench_cfg = BenchConfig(**bench_table)
    bench = bench_cfg.bench()
    final = root / "recording.rrd"
    part = root / "recording.rrd.part"
    rec = Recording(part, f"{report['scenario']['name']}-seed{report['seed']}")
    try:
        ctx = _Context(folder, report, bench, rec, bench_cfg.further_planes())
        pool = folder.pool
        steps = (
            ("bench", ctx.log_bench),
            ("robots", ctx.log_robots),
            ("candidates", lambda: ctx.log_candidates(pool, candidates_logged)),
            ("selected", lambda: ctx.log_selected(pool)),
            ("contacts", ctx.log_contacts),
            ("selection", lambda: log_selection_curves(rec, folder, report)),
            ("identification", lambda: log_identification(rec, folder)),
            ("validation", lambda: log_validation(rec, folder, report)),
            ("summary", lambda: log_summary(rec, report)),
            (
                "blueprint",
                lambda: rec.rec.send_blueprint(
                    campaign_blueprint(
                        list(ctx.robots),
                        list(report["selection"]),
                        None if ctx.marks is None else ctx.marks.focus_m(),
                    )
                ),
            ),
        )
        for name, step in steps:
            step()
            if step_bytes is not None:
                rec.rec.flush()
                step_bytes[name] = part.stat().st_size - sum(step_bytes.values())
    except BaseException:
        rec.close()
        part.unlink(missing_ok=True)
        raise
    rec.close()
    os.replace(part, final)
    return final


def rest_indexes() -> list[rr.TimeColumn]:
    """One row at `REST_INDEX` on every timeline."""
    return [
        rr.TimeColumn(name, sequence=[REST_INDEX])
        if kind == "sequence"
        else rr.TimeColumn(name, duration=[float(REST_INDEX)])
        for name, kind in TIMELINES.items()
    ]


PLANE_COLOR = (115, 128, 153)
"""The further planes' boards in the 3D views (the scene's colour)."""


def log_further_planes(
    rec: Recording, planes: Sequence[BenchPlane], truth: GeometricErrors
) -> dict[str, np.ndarray]:
    """Each further plane of the bench as ``world/planes/<name>``: its board (a box behind its
    face) at its TRUE pose, as the MuJoCo scene has it, and ``.../nominal`` its face's outline at
    the nominal pose. Returns name -> the true 4x4 plane frame logged."""
    from planecal.sim.world.truth import true_further_plane_in_world

    out = {}
    for p in planes:
        T = out[p.name] = true_further_plane_in_world(p, truth)
        T_box = T.copy()
        T_box[:3, 3] = T[:3, :3] @ [0.0, 0.0, -p.thickness_m / 2] + T[:3, 3]
        half = [p.size_m[0] / 2, p.size_m[1] / 2, p.thickness_m / 2]
        rec.log_box(f"world/planes/{p.name}", T_box, half, PLANE_COLOR)
        hx, hy = half[0], half[1]
        face = np.array([[hx, hy, 0], [-hx, hy, 0], [-hx, -hy, 0], [hx, -hy, 0], [hx, hy, 0]])
        N = p.plane_in_world()
        rec.rec.log(
            f"world/planes/{p.name}/nominal",
            rr.LineStrips3D([face @ N[:3, :3].T + N[:3, 3]], radii=0.002, colors=[(120, 120, 120)]),
            static=True,
        )
    return out


class _Context:
    """What the logging steps share: the folder, its report, the bench and the robots."""

    def __init__(
        self,
        folder: CampaignFolder,
        report: dict,
        bench: Bench,
        rec: Recording,
        planes: Sequence[BenchPlane] = (),
    ):
        self.folder, self.report, self.bench, self.rec = folder, report, bench, rec
        self.planes = tuple(planes)
        self.truth = folder.require(folder.truth, "stages/truth.json (the truth stage)").errors
        self.robots: dict[str, StandingBase] = {}
        self.marks: ContactMarks | None = None

    def log_bench(self) -> None:
        """The table box at its TRUE pose, the nominal and identified table tops, the feet."""
        from planecal import sim
        from planecal.sim.world.truth import true_plane_in_world

        t = self.bench.table
        T_plane = self.T_plane = true_plane_in_world(self.bench, self.truth)
        T_box = T_plane.copy()
        T_box[:3, 3] = T_plane[:3, :3] @ [0.0, 0.0, -t.thickness_m / 2] + T_plane[:3, 3]
        self.rec.log_box(
            "world/table", T_box, [t.size_xy_m[0] / 2, t.size_xy_m[1] / 2, t.thickness_m / 2]
        )
        hx, hy = t.size_xy_m[0] / 2, t.size_xy_m[1] / 2
        top = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy], [hx, hy]])
        self._outline("world/table_top/nominal", t.plane_in_world(), top, (120, 120, 120))
        for side, planes in self.report.get("plane_in_sole", {}).items():
            T = self.bench.foot_in_world(side) @ np.asarray(planes["identified"])
            self._outline(f"world/table_top/identified_{side}", T, top, SIDE_COLORS[side])
        log_further_planes(self.rec, self.planes, self.truth)
        scene = sim.build_scene(GeometricErrors.zero(), self.bench)
        self.encoder_names = list(scene.joint_names)
        for side in CHAIN_NAMES:
            sole = sim.sole_polygon(scene, side)
            self._outline(
                f"world/feet/{side}",
                self.bench.foot_in_world(side),
                np.vstack([sole, sole[:1]]),
                SIDE_COLORS[side],
            )

    def _outline(self, entity: str, T_world: np.ndarray, xy: np.ndarray, color) -> None:
        P = np.column_stack([xy, np.zeros(len(xy))]) @ T_world[:3, :3].T + T_world[:3, 3]
        self.rec.rec.log(entity, rr.LineStrips3D([P], radii=0.002, colors=[color]), static=True)

    def log_robots(self) -> None:
        """Meshes of each robot, the bench gripper (fingertip spheres and their rods) on its
        own contact frames, and its half-sitting rest rows on every timeline."""
        g = self.bench.gripper
        rest = half_sitting()
        names, q_rest = list(rest), np.array([list(rest.values())])
        for label, (meshes, rgba) in ROBOTS.items():
            text = self.folder.urdf(label)
            if text is None:
                continue
            self.rec.log_robot(label, text, meshes, rgba)
            self.robots[label] = StandingBase(text, self.bench.foot_in_world("left"))
            tips = g.fingertip_centers_in_contact()
            rods = [
                np.vstack([c, c + [0.0, 0.0, g.contact_depth_m - ROD_TOP_BELOW_TOOL_M]])
                for c in tips
            ]
            for side in CHAIN_NAMES:
                frame = rr.CoordinateFrame(f"{label}/{side}_contact")
                self.rec.rec.log(
                    f"robot_{label}/fingertips/{side}",
                    rr.Points3D(tips, radii=g.fingertip_radius_m, colors=[SIDE_COLORS[side]]),
                    frame,
                    static=True,
                )
                self.rec.rec.log(
                    f"robot_{label}/fingertip_rods/{side}",
                    rr.LineStrips3D(rods, radii=ROD_RADIUS_M, colors=[(170, 170, 180)]),
                    frame,
                    static=True,
                )
            base = self.robots[label].base_poses(names, q_rest)
            self.rec.log_postures(label, names, q_rest, base, rest_indexes())

    def log_candidates(self, pool: Pool, candidates_logged: int) -> None:
        """Up to ``candidates_logged`` pool candidates (evenly spread), nominal robot."""
        n = len(pool.q)
        rows = np.unique(np.linspace(0, n - 1, min(candidates_logged, n)).round().astype(int))
        if n == 0 or len(rows) == 0:
            return
        index = [rr.TimeColumn("candidate", sequence=rows)]
        self.rec.log_postures(
            "nominal", pool.joint_names.tolist(), pool.q[rows], pool.base_pose[rows], index
        )
        self._targets("candidates/target", pool, rows, index)
        self.rec.log_series("candidates/com_margin_m", pool.com_margin_m[rows], index)
        self.rec.log_series("candidates/clearance_m", pool.clearance_m[rows], index)

    def log_selected(self, pool: Pool) -> None:
        """The selected postures (report.json's pool_rows), nominal robot, chain after chain."""
        rows = np.array(
            [r for s in self.report["selection"].values() for r in s["pool_rows"]], dtype=int
        )
        if len(rows) == 0:
            return
        index = [rr.TimeColumn("selected", sequence=np.arange(len(rows)))]
        self.rec.log_postures(
            "nominal", pool.joint_names.tolist(), pool.q[rows], pool.base_pose[rows], index
        )
        self._targets("selected/target", pool, rows, index)
        self.rec.log_series("selected/pool_row", rows, index)

    def _targets(self, entity: str, pool: Pool, rows: np.ndarray, index) -> None:
        """The planned contact point of each row on the nominal table top."""
        T = self.bench.table.plane_in_world()
        xy = pool.targets[pool.target[rows]]
        P = np.column_stack([xy, np.zeros(len(rows))]) @ T[:3, :3].T + T[:3, 3]
        colors = np.array([SIDE_COLORS[c] for c in pool.chain[rows]], dtype=np.uint8)
        self.rec.rec.send_columns(
            entity,
            indexes=index,
            columns=rr.Points3D.columns(
                positions=P, colors=colors, radii=np.full(len(rows), 0.012)
            ),
        )

    def log_contacts(self) -> None:
        """Each played contact's series, the true robot moved by its encoders on sim_time,
        every robot at each contact's recorded posture on the contact timeline (where each
        model believes the hand is, from the same encoders), and the marks of the true
        contacts (`ContactMarks`)."""
        played = self.folder.require(
            self.folder.experiment, "stages/experiment.json (the experiment stage)"
        ).contacts
        log = ContactLog(self.rec, self.folder, played, MOTION_PERIOD_S, CONTACT_GAP_S)
        names, Q = self.encoder_names, log.motion_encoders
        if "truth" in self.robots and len(Q):
            self.rec.log_motion(
                "truth",
                names,
                Q,
                self.robots["truth"].base_poses(names, Q),
                "sim_time",
                log.motion_times,
                MOTION_TOL_RAD,
                MOTION_TOL_M,
            )
        for label, base in self.robots.items():
            if len(log.recorded):
                self.rec.log_postures(
                    label, names, log.recorded, base.base_poses(names, log.recorded), "contact"
                )
        if "truth" in self.robots and log.contacts:
            self.marks = ContactMarks(
                log.contacts,
                log.recorded,
                names,
                self.robots["truth"],
                self.bench.gripper,
                self.T_plane,
            )
            self.marks.log(self.rec)
