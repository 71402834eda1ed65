"""Contacts on the boards of a bench of several planes (issue 28): a small candidate pool on
every plane of a scenario, then every board candidate played in MuJoCo on seeded truths.

Prints, per plane and chain, the targets, reachable targets, attempts, accepted and kept
candidates of the pool; then, per plane, how many played contacts ended truly 3-point on that
plane, the wrist F/T normal force and the true contact frame's height and tilt on the true
plane at the recorded instant (median [min, max]).

    .venv/bin/python scripts/research/planes_contacts.py scenarios/three_planes.toml \
        --per-chain 40 --target-grid 1 2 --seeds 0 1 2 3 4
"""

from __future__ import annotations

import argparse
import collections
import dataclasses
import json
import tempfile
import time

import numpy as np

from planecal import sim
from planecal.models.geometric_errors import GeometricErrors
from planecal.scenario import load_scenario
from planecal.sim.candidates import build_pool


def _spread(values) -> str:
    v = np.asarray(values, dtype=float)
    if v.size == 0:
        return "-"
    return f"{np.median(v):.3f} [{v.min():.3f}, {v.max():.3f}]"


def main() -> None:
    """Build the pool, play its board candidates, print the counts."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario")
    ap.add_argument("--per-chain", type=int, default=40)
    ap.add_argument("--target-grid", type=int, nargs=2, default=(1, 2))
    ap.add_argument("--plane-target-grid", type=int, nargs=2, default=(3, 3))
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    ap.add_argument("--table", action="store_true", help="play the table candidates too")
    args = ap.parse_args()
    sc = load_scenario(args.scenario)
    bench = sc.bench.bench()
    cfg = dataclasses.replace(
        sc.candidates,
        per_chain=args.per_chain,
        target_grid=tuple(args.target_grid),
        plane_target_grid=tuple(args.plane_target_grid),
    )
    cpu = time.process_time()
    with tempfile.TemporaryDirectory() as out:
        pool, stats = build_pool(cfg, out, bench, workers=1, progress=False)
    print(f"pool: {len(pool)} candidates, {stats['attempts']} attempts, cache {stats['cache']}")
    print(json.dumps(stats.get("per_plane", {}), indent=1))
    print("rejected:", {k: v for k, v in stats["rejected"].items() if v})
    planes = pool.row_planes()
    rows = [r for r in range(len(pool)) if args.table or planes[r] != "table"]
    o = sim.ContactConfig()
    limits = cfg.motion_limits()
    out_by: dict = collections.defaultdict(lambda: collections.defaultdict(list))
    for seed in args.seeds:
        truth = GeometricErrors.sample(seed, planes=[p.name for p in bench.planes])
        robot = sim.SimRobot(sim.build_scene(truth, bench))
        for r in rows:
            robot.stand()
            side, plane = str(pool.chain[r]), str(planes[r])
            goal = robot.planning.configuration(
                dict(zip(pool.joint_names.tolist(), pool.q[r])), pool.base_pose[r]
            )
            res = sim.play_contact(robot, side, goal, o, limits, plane=plane)
            d = out_by[plane]
            d["played"].append(1)
            d["reason:" + res.reason].append(1)
            if res.truth is not None:
                d["three_point"].append(int(res.truth.three_point))
                d["force_n"].append(res.wrench_mean[2])
                d["tangential_n"].append(float(np.hypot(*res.wrench_mean[:2])))
                d["z_mm"].append(1e3 * res.truth.z_m)
                d["tilt_deg"].append(np.degrees(res.truth.tilt_rad))
    for plane, d in out_by.items():
        reasons = {k[7:]: len(v) for k, v in d.items() if k.startswith("reason:")}
        print(
            f"{plane}: played {len(d['played'])}, truly 3-point {sum(d['three_point'])}, "
            f"reasons {reasons}\n  wrist normal force [N] {_spread(d['force_n'])} "
            f"(target {o.target_force_n}), tangential [N] {_spread(d['tangential_n'])}\n"
            f"  true z on the true plane [mm] {_spread(d['z_mm'])}, tilt [deg] "
            f"{_spread(d['tilt_deg'])}"
        )
    print(f"CPU {time.process_time() - cpu:.1f} s (seeds {args.seeds})")


if __name__ == "__main__":
    main()
