"""Benchmark of the virtual experiment: wall and simulated seconds per contact.

Plays N contacts per chain at seeded random table targets with the default injected errors
and prints, with the machine it ran on: wall seconds per contact (planning included),
simulated seconds per contact, the split by phase, and the outcomes; and the physics' own rate
(MuJoCo steps per CPU second of the scene while the robot stands), the limit of any controller,
with each chain's CPU cost per contact against it. Target (issue 27): <= 0.5 s of one core per
contact on the 2-core development machine (shared: report the load with the timings).

    .venv/bin/python scripts/bench_contacts.py --targets 20 --chains left right
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

_HERE = Path(__file__).parent

from planecal import sim  # noqa: E402
from planecal.calib import GeometricErrors  # noqa: E402
from planecal.core.atomic import atomic_write_text  # noqa: E402
from planecal.sim.control.contact_result import PHASES  # noqa: E402


def bench_chain(side: str, n: int, seed: int, error_seed: int) -> dict:
    t0 = time.perf_counter()
    robot = sim.SimRobot(sim.build_scene(GeometricErrors.sample(error_seed)))
    robot.stand()
    setup_s = time.perf_counter() - t0
    rate = robot.physics_rate()  # the standing robot: the limit of the scene
    targets = sim.random_targets(robot.scene.bench, side, n, seed)
    phase_s = np.zeros(len(PHASES))
    period = sim.ContactConfig().control_period_s
    failures = []

    def on_result(i, res):
        phases = np.asarray(res.series.phase, dtype=int)  # empty when planning failed
        phase_s[:] += np.bincount(phases, minlength=len(PHASES)) * period
        if not res.success:
            ph = PHASES[res.series.phase[-1]] if len(res.series.phase) else "planning"
            failures.append(
                {
                    "target": i,
                    "reason": res.reason,
                    "phase": ph,
                    "t_s": round(res.sim_time_s, 3),
                    "detail": res.detail,
                }
            )

    cpu = time.process_time()
    results, summary = sim.play_targets(robot, side, targets, on_result=on_result)
    cpu = time.process_time() - cpu
    walls = [r.wall_time_s for r in results]
    return {
        "chain": side,
        "seed": seed,
        "setup_s": setup_s,
        **summary.to_json_dict(),
        "cpu_s_per_contact": cpu / n,
        "physics_steps_per_cpu_s": rate,
        "physics_real_time_factor": rate * robot.scene.model.opt.timestep,
        "failure_details": failures,
        "wall_s_per_contact_median": float(np.median(walls)),
        "episode_wall_s_per_contact": float(np.mean(walls)),
        "planning_s_per_contact": summary.wall_s_per_contact - float(np.mean(walls)),
        "sim_s_per_phase": dict(zip(PHASES, (phase_s / n).round(3).tolist())),
    } | _physics_ratio(cpu / n, summary.sim_s_per_contact, rate * robot.scene.model.opt.timestep)


def _physics_ratio(cpu_s: float, sim_s: float, physics_factor: float) -> dict:
    """A contact's CPU seconds against what the physics alone needs for its simulated time."""
    physics_s = sim_s / physics_factor
    return {
        "physics_only_s_per_contact": physics_s,
        "cpu_over_physics": cpu_s / physics_s,
        "real_time_factor_per_core": sim_s / cpu_s,
    }


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--targets", type=int, default=20, help="contacts per chain (default 20)")
    p.add_argument("--chains", nargs="+", default=["left", "right"], choices=["left", "right"])
    p.add_argument(
        "--seed",
        type=int,
        nargs="+",
        default=[0],
        help="targets seed(s) (default 0); each seed is one batch per chain",
    )
    p.add_argument("--error-seed", type=int, default=0, help="injected errors seed (default 0)")
    p.add_argument("--json", type=Path, default=None, help="also write the results here")
    args = p.parse_args()
    machine = {
        "platform": platform.platform(),
        "processor": platform.processor(),
        "cpu_count": os.cpu_count(),
        "python": platform.python_version(),
        "load_average": os.getloadavg(),
    }
    print(
        f"machine: {machine['platform']}, {machine['cpu_count']} CPUs, load "
        f"{machine['load_average'][0]:.2f} (shared machine: timings are noisy)"
    )
    out = {"machine": machine, "chains": []}
    for seed, side in ((s, c) for s in args.seed for c in args.chains):
        r = bench_chain(side, args.targets, seed, args.error_seed)
        out["chains"].append(r)
        print(
            f"seed {seed} {side:>5}: {r['succeeded']}/{r['attempted']} ok (3-point "
            f"{r['three_point']}), cpu {r['cpu_s_per_contact']:.3f} s/contact, "
            f"wall {r['wall_s_per_contact']:.3f} s/contact (median episode "
            f"{r['wall_s_per_contact_median']:.3f}, planning {r['planning_s_per_contact']:.3f})"
            f", simulated {r['sim_s_per_contact']:.2f} s/contact, real-time factor "
            f"{r['sim_s_per_contact'] / r['wall_s_per_contact']:.1f}x"
        )
        print(
            f"       physics alone (standing): {r['physics_steps_per_cpu_s']:.0f} steps per CPU s"
            f" = {r['physics_real_time_factor']:.1f}x real time; the contact: "
            f"{r['real_time_factor_per_core']:.1f}x real time per core, "
            f"{r['cpu_over_physics']:.1f}x the physics' own cost"
        )
        print(
            "       simulated s per phase: "
            + ", ".join(f"{k} {v:.2f}" for k, v in r["sim_s_per_phase"].items() if v)
        )
        print(
            f"       true z max {r['true_z_mm_max']:.3f} mm, tilt max "
            f"{r['true_tilt_deg_max']:.4f} deg, peak force max {r['peak_force_n_max']:.1f} N"
        )
        for f in r["failure_details"]:
            print(
                f"       failed #{f['target']} {f['reason']} in {f['phase']} at {f['t_s']} s:"
                f" {f['detail']}"
            )
        sys.stdout.flush()
        if args.json is not None:  # written as it goes
            atomic_write_text(args.json, json.dumps(out, indent=2) + "\n")
    ok = sum(r["succeeded"] for r in out["chains"])
    n = sum(r["attempted"] for r in out["chains"])
    print(
        f"total: {ok}/{n} ok ({100 * ok / n:.1f} %), cpu "
        f"{np.mean([r['cpu_s_per_contact'] for r in out['chains']]):.3f} s/contact, wall "
        f"{np.mean([r['wall_s_per_contact'] for r in out['chains']]):.3f} s/contact, "
        f"{np.median([r['cpu_over_physics'] for r in out['chains']]):.1f}x the physics' own "
        f"cost (median over the chains), load "
        f"{os.getloadavg()[0]:.2f}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
