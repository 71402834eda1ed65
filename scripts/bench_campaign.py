"""Benchmark of a whole campaign from a cold start: the wall time of each stage, in seconds and
against the physics' own rate, with the machine it ran on.

Runs ``planecal campaign`` on a scenario (default ``scenarios/paper.toml``) in a fresh folder with
an empty pool cache of its own (``PLANECAL_CACHE`` set to a new temporary directory, so the
candidate pool is generated as a researcher who changed a candidate option would), then prints
each stage's wall seconds from report.json ``timings_s``, the campaign's CPU seconds, and each
stage's time in units of the scene's physics: how many seconds of the standing robot MuJoCo
steps in that time on one core of this machine (`planecal.sim.SimRobot.physics_rate`). That
unit makes the figure mean the same on a faster or slower machine. Target (issue 27): the
``paper`` campaign in at most 4 minutes on 2 cores.

    .venv/bin/python scripts/bench_campaign.py                         # paper, 2 workers
    .venv/bin/python scripts/bench_campaign.py --scenario scenarios/quick.toml --json out.json
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from planecal.campaign.folder import CampaignFolder
from planecal.core.atomic import atomic_write_text
from planecal.core.machine import machine_line

_ROOT = Path(__file__).resolve().parent.parent


def physics_factor(scenario: Path, seed: int | None) -> dict:
    """The scenario's true robot standing: MuJoCo steps per CPU second and the real-time factor
    they make (simulated seconds per CPU second)."""
    from planecal.campaign.stages.truth import sample_truth
    from planecal.campaign.workers import build_robot
    from planecal.scenario import load_scenario

    sc = load_scenario(scenario)
    truth = sample_truth(sc, sc.seed if seed is None else seed)
    robot = build_robot(sc.experiment, sc.bench.bench(), truth)
    robot.stand()
    rate = robot.physics_rate()
    return {
        "steps_per_cpu_s": rate,
        "real_time_factor": rate * robot.scene.model.opt.timestep,
    }


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scenario", type=Path, default=_ROOT / "scenarios" / "paper.toml")
    p.add_argument("--seed", type=int, default=None, help="campaign seed (default: the scenario's)")
    p.add_argument("--workers", type=int, default=2, help="worker processes (default 2)")
    p.add_argument("--out", type=Path, default=None, help="campaign folder (default: a temp dir)")
    p.add_argument("--json", type=Path, default=None, help="also write the results here")
    args = p.parse_args()
    if not args.scenario.is_file():
        print(f"error: no scenario file {args.scenario}", file=sys.stderr)
        return 2
    if args.workers < 1:
        print(f"error: --workers must be >= 1; got {args.workers}", file=sys.stderr)
        return 2
    print(machine_line())
    physics = physics_factor(args.scenario, args.seed)
    print(
        f"physics alone (the scenario's robot standing): {physics['steps_per_cpu_s']:.0f} "
        f"MuJoCo steps per CPU s = {physics['real_time_factor']:.1f}x real time per core"
    )
    with tempfile.TemporaryDirectory(prefix="planecal_bench_campaign_") as tmp:
        out = args.out or Path(tmp) / "campaign"
        cmd = [
            str(Path(sys.executable).parent / "planecal"),
            "campaign",
            str(args.scenario),
            "--out",
            str(out),
            "--workers",
            str(args.workers),
            "--quiet",
        ]
        if args.seed is not None:
            cmd += ["--seed", str(args.seed)]
        env = {**os.environ, "PLANECAL_CACHE": str(Path(tmp) / "cache")}  # empty: a cold start
        load0 = os.getloadavg()[0]
        t0 = time.perf_counter()
        done = subprocess.run(cmd, env=env, check=False)
        wall = time.perf_counter() - t0
        if done.returncode != 0:
            print(f"error: the campaign exited {done.returncode}", file=sys.stderr)
            return 1
        usage = resource.getrusage(resource.RUSAGE_CHILDREN)
        folder = CampaignFolder(out)
        report = folder.require(folder.report(), "report.json")
    timings = report["timings_s"]
    factor = physics["real_time_factor"]
    stages = {k: v for k, v in timings.items() if k not in ("total", "this_run")}
    result = {
        "machine": machine_line(),
        "scenario": str(args.scenario),
        "seed": args.seed,
        "workers": args.workers,
        "physics": physics,
        "wall_s": wall,
        "cpu_s": usage.ru_utime + usage.ru_stime,
        "load_average_start_end": [load0, os.getloadavg()[0]],
        "timings_s": timings,
        "physics_seconds": {k: v * factor for k, v in stages.items()},
    }
    print(f"{'stage':<18} {'wall s':>8} {'physics s':>10}")
    for k, v in stages.items():
        print(f"{k:<18} {v:8.1f} {v * factor:10.0f}")
    print(
        f"{'total':<18} {timings['total']:8.1f} {timings['total'] * factor:10.0f}   (command: "
        f"{wall:.0f} s wall, {result['cpu_s']:.0f} s CPU on {args.workers} worker(s), load "
        f"{load0:.1f} -> {os.getloadavg()[0]:.1f})"
    )
    print(
        "physics s: the simulated seconds of the standing robot that one core of this machine "
        "steps in that wall time"
    )
    if args.json is not None:
        atomic_write_text(args.json, json.dumps(result, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
