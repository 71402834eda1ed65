"""Play the logged postures of one chain on the seeded true robot: the campaign's experiment.

Each logged posture becomes a candidate of a pool built from the logs (its 32 joint angles, and
the base pose that puts the left sole at its standing placement: the stance the logs have), on
the bench whose table is where the logs put it (`planecal.replay.table.logged_bench`). The
contacts are played by the campaign's own machinery: `planecal.campaign.workers.Players` on the
true robot of ``planecal.campaign.run.sample_truth(scenario, seed)`` with the scenario's
``[experiment]``, through `planecal.campaign.stages.experiment.play_planned` (each contact from the
standing robot with its own noise stream; the certified motion with the scenario's motion
limits, then the admittance loop) and with no replacement: every logged posture is played once,
and one that fails keeps its reason. The encoders recorded at each successful contact (all 32,
averaged over the recording window) are written as CSV in the real logs' format.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from planecal.calib.design.pool import Pool
from planecal.models import Bench, get_chain
from planecal.models.geometric_errors import GeometricErrors
from planecal.replay.logs import (
    REAL_JOINT_ORDER,
    LoggedPosture,
    chain_postures,
    output_name,
    write_csv,
)
from planecal.replay.sessions import replay_sessions, session_truth
from planecal.replay.table import logged_bench

IDLE_MARGIN_RAD = 0.03
"""Distance [rad] from its limits that an idle joint (the other arm, the head) is brought to
when the log has it beyond (the certificate's own ``joint_margin_rad``)."""


REPLAY_LIMITS = {"joint_margin_rad": 0.005, "clearance_m": 0.0005, "descent_body_rad": 1.5}
"""The certificate's margins that a replay relaxes (`MotionLimitsConfig` fields; the rest are the
scenario's). They keep a pool's candidates away from what might fail on the true robot; a
logged posture was held by the real one, so only what the simulated robot cannot do should
refuse it. On the real TALOS logs with the campaign's limits, 6 of 30 left and 5 of 38 right
postures were certified: the real robot stood its chain joints 5-30 mrad from their limits
(``joint_margin_rad`` 0.03: 12 postures), its knees' convex hulls 0.4-3.2 mm apart
(``clearance_m`` 0.005: 15), and at far reaches the arm alone cannot lift the hand to the
transfer height, so the transfer pose moves the body 0.5-1.3 rad (``descent_body_rad`` 0.3: 8).
What still refuses a posture is physical: a joint beyond its limits, a torque beyond the URDF's
effort (the torso pitch at 95-149 % of its 78 N m), a collision, the balance."""


REPLAY_CONTACT = {"min_balance_margin_m": -0.03}
"""The contact options a replay relaxes (`ContactConfig` fields). The soles are welded, so the
centre of pressure is a monitor, not a fall: the real robot held every logged posture, some with
its nominal CoP within a few mm of the heel, and a compliant truth (`talos_lab`) sags by
millimetres at the CoM and moves it 0.5-3 mm past the polygon's edge (13 of 21 left_train
postures refused at 1e4 N m/rad with the bound at 0; at -20 mm the right chain still lost 2-8
postures a seed at 21-27 mm). A CoP up to 30 mm past the edge is kept."""


def replay_contact_options(scenario):
    """The contact options of a replay: the controller's defaults with `REPLAY_CONTACT` and the
    scenario's ``[experiment] contact_force_n`` (when > 0) as the held normal force."""
    from planecal import sim

    extra: dict[str, Any] = dict(REPLAY_CONTACT)
    f = scenario.experiment.contact_force_n
    if f > 0:
        extra["target_force_n"] = float(f)
    return sim.ContactConfig(**extra)


def replay_limits(scenario):
    """The motion limits of a replay: the scenario's candidates' with `REPLAY_LIMITS`."""
    import dataclasses

    return dataclasses.replace(scenario.candidates.motion_limits(), **REPLAY_LIMITS)


def idle_joints(side: str) -> tuple[str, ...]:
    """The joints of the posture that neither carry the robot nor touch the table: the other
    arm and the head (the grippers are not servoed to a contact either)."""
    other = "right" if get_chain(side).side == "left" else "left"
    return tuple(j for j in REAL_JOINT_ORDER if j.startswith((f"arm_{other}_", "head_")))


def playable_joints(
    p: LoggedPosture, side: str, margin_rad: float = IDLE_MARGIN_RAD
) -> tuple[dict[str, float], dict[str, tuple[float, float]]]:
    """The logged joints with each idle joint (`idle_joints`) beyond ``margin_rad`` of its URDF
    limits brought inside them, and what moved: joint -> (logged, played) [rad].

    The real TALOS logs hold idle arms beyond the URDF's limits (arm_<other>_1 in 11 of the 30
    left and 8 of the 38 right postures) and the head at its stops; the simulated servos cannot
    go there and the certificate refuses a goal within its margin of a limit. The chain's joints
    (the legs, the torso, the touching arm) are never changed: a posture whose chain is out of
    its limits is reported as the certificate refuses it."""
    from planecal.models import joint_limits

    limits = joint_limits()
    joints = dict(p.joints)
    moved = {}
    for j in idle_joints(side):
        lo, hi = limits[j]
        v = float(np.clip(joints[j], lo + margin_rad, hi - margin_rad))
        if v != joints[j]:
            moved[j] = (joints[j], v)
            joints[j] = v
    return joints, moved


def replay_pool(postures: Sequence[LoggedPosture], side: str, bench: Bench) -> Pool:
    """A candidate pool whose rows are the logged postures, in their order (the idle joints
    within their limits: `playable_joints`).

    The base pose of each row puts the left sole at its standing placement
    (`PlanningModel.base_from_foot`); the table targets are the nominal contact points in the
    logged table's plane frame (information only: the goal is the posture).
    """
    from planecal import sim
    from planecal.calib.model.kinematics import ChainModel

    side = get_chain(side).side
    planning = sim.PlanningModel(bench=bench)
    names = np.array(sorted(postures[0].joints), dtype=str)
    played = [playable_joints(p, side)[0] for p in postures]
    q = np.array([[j[n] for n in names] for j in played])
    base = np.array([planning.base_from_foot(j, "left") for j in played])
    P = bench.table.plane_in_world()
    F = bench.foot_in_world(side)
    cm = ChainModel(side, np.linalg.inv(F) @ P, bench.contact_in_tool(side))
    targets = np.array(
        [(np.linalg.inv(P) @ F @ cm.foot_to_contact(p.chain_vector(side)))[:2, 3] for p in postures]
    )
    n = len(postures)
    c = bench.contact_in_tool(side)
    offset = np.r_[c[:3, 3], 0.0, 0.0, 0.0, 1.0]  # a pure offset (Gripper.contact_in_tool)
    return Pool(
        joint_names=names,
        q=q,
        base_pose=base,
        chain=np.full(n, side),
        target=np.arange(n),
        targets=targets,
        target_chain=np.full(n, side),
        contact_offset=np.tile(offset, (n, 1)),
        plane=np.r_[P[2, 3], P[:3, 2]],
        ik_residual=np.zeros(n),
        com_margin_m=np.zeros(n),
        clearance_m=np.zeros(n),
        yaw_rad=np.zeros(n),
        attempt=np.arange(n),
    )


@functools.cache
def scene_joint_names() -> tuple[str, ...]:
    """The 32 encoders of the simulated robot in scene order (the columns of a contact's
    ``encoders_rad`` series)."""
    from planecal import sim

    return tuple(sim.build_scene().joint_names)


def recorded_encoders(
    series: dict, q_chain: Sequence[float], side: str, contact_options=None, scene_options=None
) -> dict[str, float]:
    """All 32 encoders [rad] of a recorded contact, by name: the mean of the series' last
    recording window (the last ``record`` phase's final samples, as `ContactEpisode.record`
    averages them).

    The record's own (15,) chain encoders ``q_chain`` must be what that mean gives for the
    chain's joints (it is the same mean of the same samples), else it raises.
    """
    from planecal import sim
    from planecal.core.errors import PlanecalError

    o = contact_options or sim.ContactConfig()
    so = scene_options or sim.SceneConfig()
    dt = max(1, int(round(o.control_period_s / so.timestep_s))) * so.timestep_s
    n_window = max(1, int(round(o.record_window_s / dt)))
    phase = np.asarray(series["phase"])
    rec = np.flatnonzero(phase == sim.PHASES.index("record"))
    if rec.size < n_window:
        raise PlanecalError("the contact's series holds no recording window")
    end = rec[-1] + 1
    enc = np.asarray(series["encoders_rad"])[end - n_window : end]
    mean = np.mean(list(enc), axis=0)
    joints = dict(zip(scene_joint_names(), map(float, mean)))
    chain = np.array([joints[j] for j in get_chain(side).joints])
    if not np.allclose(chain, q_chain, rtol=0, atol=1e-12):
        raise PlanecalError(
            "the recorded chain encoders differ from the series' recording "
            f"window by {np.abs(chain - np.asarray(q_chain)).max():.3g} rad"
        )
    return joints


@dataclass
class SeedReplay:
    """What one seed's replay left: each posture's record and the CSV files written."""

    seed: int
    contacts: list[dict]
    files: dict[str, list[Path]]
    """role -> the CSV files written (one per logged file of that role)."""
    wall_s: float


def replay_seed(
    scenario,
    side: str,
    postures: Sequence[LoggedPosture],
    seed: int,
    out: Path,
    workers: int = 1,
    resume: bool = False,
    progress: Callable[[str], None] | None = None,
    n_files: dict[str, int] | None = None,
    effort_scale: float = 1.0,
) -> SeedReplay:
    """Play every logged posture of ``side`` on the true robot of ``seed``; write the recorded
    encoders into ``out`` (``<side>_train.csv``, ``<side>_validation.csv``, ``contacts.json``,
    and each contact's record and series under ``contacts/``).

    Args:
        scenario: the loaded scenario (its [truth], [bench], [experiment] and the candidates'
            motion limits).
        side: the chain.
        postures: the logged postures (`planecal.replay.logs.read_logged`).
        seed: the truth's seed (`planecal.campaign.run.sample_truth`) and the contacts' noise.
        out: the seed's folder.
        workers: processes playing the contacts (the numbers do not depend on it).
        resume: reuse the contacts already played in ``out`` with the same inputs.
        progress: called once per contact played, with a short label.
        n_files: role -> number of logged files of that role (names the CSV files).
        effort_scale: factor on every joint's effort limit (`planecal.replay.players`; 1: the
            URDF's, as the campaign's robot).
    """
    import time

    from planecal.campaign.folder import CampaignFolder
    from planecal.campaign.stages.experiment import play_planned
    from planecal.campaign.stages.truth import sample_truth
    from planecal.campaign.workdir import WorkDir
    from planecal.core.jsonio import input_hash
    from planecal.replay.players import ReplayPlayers, ReplaySpec

    t0 = time.perf_counter()
    side = get_chain(side).side
    work = WorkDir(out)
    if not resume:
        work.clear()
    bench = logged_bench(side, chain_postures(postures, side), scenario.bench.bench())
    truth = sample_truth(scenario, seed)
    pool = replay_pool(postures, side, bench)
    options = replay_contact_options(scenario)
    limits = replay_limits(scenario)
    sessions = replay_sessions(postures, scenario.experiment, seed)
    # one scene for every posture when no session moves the table (the replay of before);
    # else one per session, its table moved by the session's offset
    plays: list[tuple[dict, list[int], tuple | None]] = [
        (dict(truth.values), list(range(len(postures))), None)
    ]
    if any(any(s.table_offset) for s in sessions):
        plays = [
            (session_truth(truth.values, s.table_offset), list(s.rows), s.table_offset)
            for s in sessions
        ]
    records = []
    for values, rows, offset in plays:
        key = input_hash(
            "replay",
            values,
            bench,
            scenario.experiment,
            options,
            limits,
            pool.q,
            pool.base_pose,
            seed,
            effort_scale,
            *(() if offset is None else (offset,)),
        )
        spec = ReplaySpec(
            values, bench, scenario.experiment, pool, options, limits, float(effort_scale)
        )
        with ReplayPlayers(spec, workers) as players:
            records += play_planned(
                players,
                {side: rows},
                {side: len(rows)},
                {side: lambda succeeded, tried: None},
                work,
                seed,
                key,
                max_attempts_factor=1.0,
                progress=progress,
            )
    by_row = {r.row: r for r in records}
    session_of = {row: k for k, s in enumerate(sessions) for row in s.rows}
    folder = CampaignFolder(work.root)
    contacts, recorded = [], {}
    for row, p in enumerate(postures):
        r = by_row[row]
        truth_rec = r.truth or {}
        contacts.append(
            {
                "role": p.role,
                "session": session_of[row],
                "file": str(p.file),
                "file_row": p.row,
                "label": p.label,
                "pool_row": row,
                "idle_joints_moved_deg": {
                    j: [float(np.degrees(a)), float(np.degrees(b))]
                    for j, (a, b) in playable_joints(p, side)[1].items()
                },
                "success": r.success,
                "reason": r.reason,
                "detail": r.detail,
                "three_point": truth_rec.get("three_point"),
                "true_z_mm": truth_rec.get("z_mm"),
                "true_tilt_deg": truth_rec.get("tilt_deg"),
                "peak_force_n": truth_rec.get("peak_force_n"),
                "wall_s": r.wall_s,
            }
        )
        if r.success:
            series = folder.require(folder.contact_series(side, row), f"contact {side} {row}")
            assert r.q_encoders is not None  # a successful contact recorded its encoders
            recorded[row] = recorded_encoders(
                {k: series[k] for k in ("phase", "encoders_rad")}, r.q_encoders, side, options
            )
    n_files = n_files or {}
    files: dict[str, list[Path]] = {}
    groups: dict[tuple[str, int], list[tuple[str, dict]]] = {}
    for row, p in enumerate(postures):
        g = groups.setdefault((p.role, p.file_index), [])
        if row in recorded:
            g.append((p.label, recorded[row]))
    for (role, k), g in sorted(groups.items()):
        name = output_name(side, role, k, n_files.get(role, 1))
        files.setdefault(role, []).append(write_csv(work.root / name, side, g))
    wall = time.perf_counter() - t0
    work.write_json(
        "contacts.json",
        {
            "chain": side,
            "seed": seed,
            "effort_scale": effort_scale,
            "truth": dict(truth.values),
            "table_plane_in_world": bench.table.plane_in_world(),
            "true_table_plane_in_world": _true_plane(bench, truth),
            "sessions": [
                {
                    **s.to_json_dict(),
                    "true_table_plane_in_world": _true_plane(
                        bench, GeometricErrors(session_truth(truth.values, s.table_offset))
                    ),
                }
                for s in sessions
            ],
            "wall_s": wall,
            "contacts": contacts,
        },
    )
    return SeedReplay(seed, contacts, files, wall)


def _true_plane(bench: Bench, truth) -> np.ndarray:
    from planecal.sim.world.truth import true_plane_in_world

    return true_plane_in_world(bench, truth)
