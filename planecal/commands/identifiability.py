"""``planecal identifiability``: which geometric parameters one plane, or a set of planes, can
identify."""

from __future__ import annotations

from planecal.commands._common import (
    add_quiet_argument,
    input_file,
    int_at_least,
    print_json,
    seed_arg,
)
from planecal.core.errors import PlanecalError

MIN_POSTURES = 20
"""Fewest postures per chain that can show every base parameter of a chain (58 base parameters,
3 equations per posture); fewer report a rank of at most 3 N, not the model's identifiability."""


def add_parser(sub) -> None:
    """Add ``planecal identifiability`` to the subcommands ``sub``."""
    p = sub.add_parser(
        "identifiability",
        help="base parameters per chain and for both chains (torso shared)",
        description="Pivoted-QR identifiability of the plane-contact model over random in-limit "
        "contact postures (uniform joint draws projected onto the nominal table).",
    )
    p.add_argument(
        "--postures",
        type=int_at_least(MIN_POSTURES, "3 equations per posture for 58 base parameters"),
        default=100,
        metavar="N",
        help=f"random contact postures per chain, at least {MIN_POSTURES} (default: 100)",
    )
    p.add_argument(
        "--seed",
        type=seed_arg,
        default=0,
        help="seed of the posture draw, an integer in [0, 2**32) (default: 0)",
    )
    p.add_argument(
        "--model",
        choices=("geometric", "elastic"),
        default="geometric",
        help="geometric (default), or elastic: two hip-flex compliances per leg too, "
        "under random ankle loads (the table alone)",
    )
    p.add_argument(
        "--scenario",
        type=input_file("scenario"),
        metavar="SCENARIO.toml",
        help="the bench of this scenario's [bench]: its table and its further planes "
        "(default: the default bench, the table alone)",
    )
    p.add_argument(
        "--planes",
        nargs="+",
        metavar="NAME",
        help="the plane sets to analyse, nested: table, then each further plane of the "
        "scenario's [bench] planes added in the order given (default: table, then all of them); "
        "with it, --postures counts the postures per chain and plane",
    )
    p.add_argument(
        "--finite-differences",
        action="store_true",
        help="with --scenario or --planes: also count each set's base parameters from a "
        "finite-difference regressor (the reference of the analytic count; about doubles the time)",
    )
    add_quiet_argument(p, "print nothing but the result")
    p.add_argument("--json", action="store_true", help="print the full report as JSON")
    p.set_defaults(run=run)


def run(args) -> int:
    """Run ``planecal identifiability``; returns its exit status."""
    from planecal.calib.model.identifiability import report

    if args.scenario is not None or args.planes is not None:
        return _run_planes(args)
    rep = report(n_per_chain=args.postures, seed=args.seed, elastic=args.model == "elastic")
    if args.json:
        print_json(rep)
        return 0
    print(
        f"identifiability of the {args.model} model over {args.postures} random contact "
        f"postures per chain (seed {args.seed})"
    )
    print(f"{'model':<10}{'n_params':>10}{'n_base':>8}{'n_base_joints_only':>20}")
    for label in ("left", "right", "combined"):
        r = rep[label]
        print(f"{label:<10}{r['n_params']:>10}{r['n_base']:>8}{r['n_base_joints_only']:>20}")
    print("paper: 57 per chain and 110 for the robot (joint placements alone); see README")
    return 0


def _run_planes(args) -> int:
    """``--scenario`` / ``--planes``: the nested plane sets' identifiability."""
    from planecal.calib.model.plane_sets import plane_set_report
    from planecal.config import BenchConfig
    from planecal.scenario import load_scenario

    if args.model == "elastic":
        raise PlanecalError(
            "--model elastic knows the table alone; drop --scenario and --planes, or --model"
        )
    sc = load_scenario(args.scenario) if args.scenario else None
    bench_cfg = sc.bench if sc else BenchConfig()
    rep = plane_set_report(
        bench_cfg.bench(),
        bench_cfg.further_planes(),
        args.planes,
        n_per_plane=args.postures,
        seed=args.seed,
        sigmas=sc.truth.error_sigmas() if sc else None,
        finite_differences=args.finite_differences,
    )
    if args.json:
        print_json(rep)
        return 0
    print(
        f"identifiability per plane set over {args.postures} random contact postures per chain "
        f"and plane (seed {args.seed})"
    )
    for p in rep["planes"]:
        print(f"  plane {p['name']:<12} centre {p['center_m']} m, normal {p['normal']}")
    head = (
        f"{'planes':<28}{'chain':<10}{'n_params':>9}{'n_base':>8}{'fd':>5}{'robot':>7}{'joints':>8}"
        f"{'alone':>7}{'unseen6d':>10}{'floor mm':>10}{'floor deg':>11}"
    )
    print(head)
    for entry in rep["sets"]:
        label = " + ".join(entry["planes"])
        for chain in ("left", "right", "combined"):
            r = entry[chain]
            f6 = r["perfect_data_pose6d"]
            print(
                f"{label:<28}{chain:<10}{r['n_params']:>9}{r['n_base']:>8}"
                f"{r.get('n_base_finite_differences', '-'):>5}{r['n_base_robot']:>7}"
                f"{r['n_base_joints_only']:>8}"
                f"{r['n_identifiable_alone']:>7}{r['unseen_pose_directions']:>10}"
                f"{f6['position_mm']:>10.2f}{f6['rotation_deg']:>11.3f}"
            )
        for chain in ("left", "right"):
            new = entry[chain]["newly_identifiable"]
            if len(entry["planes"]) > 1:
                print(
                    f"  {chain}: identifiable alone since {entry['planes'][-1]}: "
                    + (", ".join(new) if new else "none")
                )
    print(
        "fd: the base-parameter count from a finite-difference regressor; robot: the base "
        "parameters less the planes' own; joints: the revolute joint placements alone (all "
        "else known); alone: parameters identifiable on their own; unseen6d: "
        "unidentified directions that move the hand's 6D pose; floor: the 6D hand-pose error "
        "left with perfect data (median of truths 0-9, prior remap)"
    )
    return 0
