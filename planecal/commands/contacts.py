"""``planecal contacts``: play contacts of the virtual experiment at seeded table targets."""

from __future__ import annotations

import os
import platform
import sys
import time

from planecal.commands._common import (
    add_quiet_argument,
    dumps,
    output_dir,
    positive_int,
    print_json,
    progress_disabled,
    seed_arg,
)


def add_parser(sub) -> None:
    """Add ``planecal contacts`` to the subcommands ``sub``."""
    p = sub.add_parser(
        "contacts",
        help="play N 3-point contacts in MuJoCo at seeded random table targets",
        description="The virtual experiment: the error-injected TALOS in MuJoCo plays the "
        "paper's contact state machine (free motion, admittance go-to-contact, "
        "3-point alignment, record, release) at seeded random targets on its half "
        "of the table, and reports what really happened.",
    )
    p.add_argument(
        "--chains",
        "--chain",
        dest="chain",
        choices=("left", "right"),
        default="left",
        help="which hand touches the table: one chain, left or right (default: left)",
    )
    p.add_argument(
        "--targets",
        type=positive_int,
        default=20,
        metavar="N",
        help="number of targets (default: 20)",
    )
    p.add_argument(
        "--seed",
        type=seed_arg,
        default=0,
        help="seed of the targets, an integer in [0, 2**32) (default: 0)",
    )
    p.add_argument(
        "--error-seed",
        type=seed_arg,
        default=0,
        help="seed of the injected geometric errors, in [0, 2**32) (default: 0)",
    )
    p.add_argument(
        "--out",
        type=output_dir,
        default=None,
        metavar="DIR",
        help="write contacts.json (updated after each contact) and one npz of time "
        "series per contact into DIR",
    )
    add_quiet_argument(p, "no progress bar")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(run=run)


def run(args) -> int:
    """Run ``planecal contacts``; returns its exit status."""
    from tqdm import tqdm

    from planecal import sim
    from planecal.calib import GeometricErrors
    from planecal.core.atomic import atomic_savez
    from planecal.models.urdf import atomic_write_text

    t0 = time.perf_counter()
    truth = GeometricErrors.sample(args.error_seed)
    robot = sim.SimRobot(sim.build_scene(truth))
    robot.stand()
    targets = sim.random_targets(robot.scene.bench, args.chain, args.targets, args.seed)
    setup_s = time.perf_counter() - t0
    records: list[dict] = []
    bar = tqdm(
        total=len(targets),
        desc=f"contacts ({args.chain})",
        unit="contact",
        file=sys.stderr,
        disable=progress_disabled(args.quiet),
    )
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)

    def on_result(i: int, res) -> None:
        records.append({"target": targets[i]._asdict(), **res.to_json_dict()})
        if args.out is not None:
            atomic_savez(args.out / f"contact_{i:03d}.npz", res.series.as_arrays())
            atomic_write_text(args.out / "contacts.json", dumps(records) + "\n")
        ok = sum(r["success"] for r in records)
        bar.set_postfix_str(f"ok {ok}/{len(records)}")
        bar.update(1)

    _, summary = sim.play_targets(robot, args.chain, targets, on_result=on_result)
    bar.close()
    out = {
        "chain": args.chain,
        "seed": args.seed,
        "error_seed": args.error_seed,
        **summary.to_json_dict(),
        "setup_s": setup_s,
        "machine": {"platform": platform.platform(), "cpu_count": os.cpu_count()},
    }
    if args.json:
        print_json(out)
        return 0
    print(
        f"{summary.succeeded}/{summary.attempted} contacts reached, recorded and released "
        f"({summary.three_point} truly on three fingertips); chain {args.chain}, targets seed "
        f"{args.seed}, error seed {args.error_seed}"
    )
    if summary.failures:
        print("  failures: " + ", ".join(f"{k} {v}" for k, v in sorted(summary.failures.items())))
    print(
        f"  true contact frame at the recorded instants: |z| <= {summary.true_z_mm_max:.4f} mm,"
        f" tilt <= {summary.true_tilt_deg_max:.4f} deg; peak normal force "
        f"{summary.peak_force_n_max:.1f} N"
    )
    print(
        f"  {summary.wall_s_per_contact:.2f} s wall and {summary.sim_s_per_contact:.2f} s "
        f"simulated per contact on {platform.machine()} x{os.cpu_count()}"
    )
    return 0
