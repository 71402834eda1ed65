"""``planecal campaign``: one whole virtual calibration campaign, from a scenario file."""

from __future__ import annotations

from pathlib import Path

from planecal.commands._common import (
    add_quiet_argument,
    add_scenario_arguments,
    positive_int,
    print_json,
    progress_bars,
    seed_arg,
)


def add_parser(sub) -> None:
    """Add ``planecal campaign`` to the subcommands ``sub``."""
    p = sub.add_parser(
        "campaign",
        help="run a whole virtual calibration campaign (truth -> pool -> IROC -> "
        "MuJoCo contacts -> identification -> validation -> report)",
        description="Sample the true robot (seeded), build or reuse the candidate pool, select "
        "postures per chain with IROC, play them in MuJoCo with the admittance "
        "controller, identify both chains jointly, validate against the truth and "
        "write report.json, report.md, figures/, the three URDFs and recording.rrd "
        "into DIR. Each finished contact and stage is written as it completes.",
    )
    add_scenario_arguments(p, "scenario file (see scenarios/)", "campaign folder")
    p.add_argument(
        "--seed",
        type=seed_arg,
        default=None,
        help="campaign seed, an integer in [0, 2**32) (default: the scenario's 'seed', else 0)",
    )
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue the campaign in DIR (the same scenario and seed, campaign.json): reuse "
        "its finished stages and contacts that are sound, compute again what is missing or "
        "corrupt (with a warning naming it); without --resume, DIR must be new or empty",
    )
    p.add_argument(
        "--workers",
        type=positive_int,
        default=None,
        metavar="N",
        help="processes that build the candidate pool (when not cached) and play "
        "the contacts and validation holds (default: the machine's cores); the "
        "results are the same for any N",
    )
    add_quiet_argument(p)
    p.add_argument("--json", action="store_true", help="print report.json to stdout")
    p.set_defaults(run=run)


def run(args) -> int:
    """Run ``planecal campaign``; returns its exit status."""
    from planecal.campaign import run_campaign
    from planecal.scenario import load_scenario

    scenario = load_scenario(args.scenario)
    unit = lambda stage, total: "step" if total is None else "posture"  # noqa: E731
    with progress_bars(args.quiet, unit, "planecal campaign") as progress:
        report = run_campaign(
            scenario,
            args.out,
            seed=args.seed,
            resume=args.resume,
            progress=progress,
            workers=args.workers,
            note=progress.note,
        )
    if args.json:
        print_json(report)
        return 0
    _print_summary(report, args.out)
    return 0


def _print_summary(rep: dict, out: Path) -> None:
    e, i, v = rep["experiment"], rep["identification"], rep["validation"]
    print(f"campaign {rep['scenario']['name']!r}, seed {rep['seed']}: {out}")
    sel = ", ".join(
        f"{s} k={d['k']} ({100 * d['efficiency']:.1f} % of bound)"
        for s, d in rep["selection"].items()
    )
    print(f"  selection: {sel}")
    print(
        f"  contacts: {e['succeeded']}/{e['attempted']} succeeded"
        + (f", failures {e['failures']}" if e["failures"] else "")
    )
    print(
        f"  identification: {i['n_used']} contacts, {i['n_base']} base parameters, "
        f"{len(i['rejected'])} rejected as outliers"
    )
    print(f"  {'':<22}{'z [mm]':>10}{'roll [deg]':>12}{'pitch [deg]':>13}")
    rows = [
        ("residual RMS before", i["before"]),
        ("residual RMS after", i["after"]),
        ("validation nominal", v["nominal"]),
        ("validation calibrated", v["calibrated"]),
        ("validation true model", v["truth_floor"]),
    ]
    for label, d in rows:
        cells = "".join(
            f"{d[k]:>{w}.3f}" if d.get(k) is not None else f"{'-':>{w}}"
            for k, w in (("z_mm", 10), ("roll_deg", 12), ("pitch_deg", 13))
        )
        print(f"  {label:<22}{cells}")
    check = rep["identification"].get("covariance_check")
    if check:
        print(
            f"  covariance check (bootstrap, no truth): {check['above_tail']} of "
            f"{check['draws']} redraws beyond the chi2 99 % NEES, median NEES / dof "
            f"{check['median_over_dof']:.2f}: "
            + ("consistent" if check["consistent"] else "NOT consistent (a weak design)")
        )
    rec = rep["recovery"]
    print(
        f"  recovery: NEES {rec['nees']:.1f} for {rec['dof']} degrees of freedom; "
        f"total {rep['timings_s']['total']:.0f} s on {rep['run']['workers']} worker(s)"
    )
    recorded = rep["scenario"]["tables"].get("recording", {}).get("enabled", True)
    where = (
        f"recording: {out / 'recording.rrd'}"
        if recorded
        else "no recording ([recording] enabled = false)"
    )
    print(f"  report: {out / 'report.md'}; {where}")
