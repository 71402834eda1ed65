"""``planecal candidates``: generate the candidate posture pool of a scenario."""

from __future__ import annotations

import sys

from planecal.commands._common import (
    add_quiet_argument,
    add_scenario_arguments,
    positive_int,
    print_json,
)


def add_parser(sub) -> None:
    """Add ``planecal candidates`` to the subcommands ``sub``."""
    p = sub.add_parser(
        "candidates",
        help="candidate posture pool: whole-body contact IK with balance and collision checks",
        description="Draw the scenario's candidate postures: for each chain and target (on "
        "the table and on each of [bench] planes), uniform random joint draws projected by "
        "IPOPT onto both feet standing, the contact frame on the target's plane and the CoM "
        "inside the support polygon, then "
        "checked for joint limits and collisions. Writes DIR/pool.npz and "
        "DIR/pool_stats.json; cached under $PLANECAL_CACHE (default "
        "~/.cache/planecal).",
    )
    add_scenario_arguments(p, "scenario file ([candidates] table)", "output directory")
    p.add_argument(
        "--workers",
        type=positive_int,
        default=None,
        metavar="N",
        help="worker processes (default: all cores)",
    )
    p.add_argument("--no-cache", action="store_true", help="neither read nor write the cache")
    add_quiet_argument(p, "no progress bar")
    p.add_argument("--json", action="store_true", help="print the statistics as JSON")
    p.set_defaults(run=run)


def run(args) -> int:
    """Run ``planecal candidates``; returns its exit status."""
    from planecal.scenario import load_scenario
    from planecal.sim.candidates import build_pool

    scenario = load_scenario(args.scenario)
    cfg = scenario.candidates
    pool, stats = build_pool(
        cfg,
        args.out,
        scenario.bench.bench(),
        workers=args.workers,
        use_cache=not args.no_cache,
        progress=not args.quiet,
    )
    if args.json:
        print_json(stats)
    else:
        _print_summary(scenario.name, args.out, stats)
    short = [
        f"{s} {d['in_pool']}/{d['requested']}"
        for s, d in stats["per_chain"].items()
        if d["in_pool"] < d["requested"]
    ]
    if short:
        unreachable = (
            ", ".join(f"{t['chain']} target {t['index']}" for t in stats["unreachable_targets"])
            or "none"
        )
        print(
            f"planecal candidates: warning: fewer candidates than requested ({'; '.join(short)});"
            f" unreachable targets: {unreachable}",
            file=sys.stderr,
        )
    return 0


def _print_summary(name: str, out: str, stats: dict) -> None:
    print(
        f"candidate pool of scenario {name!r}: {stats['in_pool']} of {stats['requested']} "
        f"requested, in {out}/pool.npz (cache {stats['cache']})"
    )
    print(
        f"  {stats['attempts']} attempts in {stats['seconds']:.1f} s on {stats['workers']} "
        f"workers, acceptance {100 * stats['acceptance_rate']:.0f} %"
    )
    for side, d in stats["per_chain"].items():
        print(f"  {side:<6} {d['in_pool']:>5}/{d['requested']:<5} attempts {d['attempts']:>6}")
    for plane, chains in stats.get("per_plane", {}).items():
        print(
            f"  on {plane:<8} "
            + "; ".join(
                f"{side} {d['in_pool']} kept, {d['accepted']} accepted in {d['attempts']} "
                f"attempts, {d['reachable']}/{d['targets']} targets reachable"
                for side, d in chains.items()
            )
        )
    rej = {k: v for k, v in stats["rejected"].items() if v}
    print("  rejected: " + (", ".join(f"{k} {v}" for k, v in rej.items()) or "none"))
    st = stats["solve_time_s"]["all"]
    if st["count"]:
        print(
            f"  IK solve time [ms]: p50 {1e3 * st['p50']:.1f}, p90 {1e3 * st['p90']:.1f}, "
            f"max {1e3 * st['max']:.1f}"
        )
    bad = [
        f"{t['chain']} {t['index']}{' on ' + t['plane'] if 'plane' in t else ''} ({t['status']})"
        for t in stats["targets"]
        if t["status"] != "complete"
    ]
    if bad:
        print("  incomplete targets: " + ", ".join(bad))
