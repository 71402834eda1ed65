"""``planecal replay``: a logged design played by the virtual TALOS, calibrated as the real logs."""

from __future__ import annotations

from pathlib import Path

from planecal.commands._common import positive_int, progress_bars


def _seed(text: str) -> int:
    import argparse

    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {text!r}") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {v}")
    return v


def add_parser(sub) -> None:
    """Add ``planecal replay`` to the subcommands ``sub``."""
    p = sub.add_parser(
        "replay",
        help="replay logged contact postures in MuJoCo and compare the calibrations "
        "of the simulated and the real logs",
        description="Play every logged posture (all 32 joints) of one chain on the seeded true "
        "robot in MuJoCo (the campaign's certified motion and admittance loop), on "
        "the table fitted to the logs' nominal contact frames plus the truth's "
        "plane error; write the recorded encoders as CSV in the real logs' format "
        "(DIR/seed_N/<side>_train.csv, <side>_validation.csv); calibrate every "
        "seed's logs and the real logs with plane, offsets, lm, map and elastic "
        "(planecal identify's code path); write DIR/fidelity.json, DIR/report.md "
        "and DIR/fidelity.png. Residuals are RMS: z in mm, roll and pitch in deg.",
    )
    p.add_argument(
        "--chain",
        choices=("left", "right"),
        required=True,
        help="the chain whose logs are replayed",
    )
    p.add_argument(
        "--train",
        nargs="+",
        type=Path,
        required=True,
        metavar="CSV",
        help="training joint logs of that chain (angles in rad)",
    )
    p.add_argument(
        "--validate",
        nargs="+",
        type=Path,
        required=True,
        metavar="CSV",
        help="held-out joint logs of that chain (the split and the sessions are kept)",
    )
    p.add_argument(
        "--scenario",
        type=Path,
        required=True,
        metavar="SCENARIO.toml",
        help="scenario giving the truth ([truth] sigmas), the bench's gripper and "
        "the experiment (encoder noise [deg], ...), e.g. scenarios/default.toml",
    )
    p.add_argument(
        "--seeds",
        nargs="+",
        type=_seed,
        default=[0],
        metavar="N",
        help="seeds of the true robot and of the contacts' noise (default: 0); "
        "the results are reproducible from them",
    )
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder")
    p.add_argument(
        "--workers",
        type=positive_int,
        default=None,
        metavar="N",
        help="processes playing the contacts and running the calibrations "
        "(default: the machine's cores); the numbers do not depend on it",
    )
    p.add_argument(
        "--effort-scale",
        type=float,
        default=None,
        metavar="X",
        help="factor in [1, 10] on every joint's effort limit [N m], in the "
        "simulated actuators and the controller's model (default: the "
        "scenario's [experiment] effort_scale, 1 unless set: the URDF's, the "
        "campaign's robot). The real logs hold the torso pitch at "
        "up to 1.49 x its 78 N m: at 1 those postures are refused "
        "(motion_torque)",
    )
    p.add_argument(
        "--resume",
        action="store_true",
        help="reuse the contacts already played in DIR with the same inputs",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.add_argument("--json", action="store_true", help="print fidelity.json to stdout")
    p.set_defaults(run=run)


def run(args) -> int:
    """Run ``planecal replay``; returns its exit status."""
    from planecal.campaign.workers import check_workers
    from planecal.commands._common import print_json
    from planecal.replay.run import run_replay

    unit = lambda stage, total: "contact" if stage == "contacts" else "fit"  # noqa: E731
    with progress_bars(args.quiet, unit, "planecal replay") as progress:
        doc = run_replay(
            args.scenario,
            args.chain,
            args.train,
            args.validate,
            args.seeds,
            args.out,
            check_workers(args.workers),
            args.resume,
            progress,
            args.effort_scale,
        )
    if args.json:
        print_json(doc)
        return 0
    c = doc["contacts"]
    print(
        f"replay of the {doc['chain']} chain, seeds {' '.join(map(str, doc['seeds']))}: "
        f"{c['true_three_point']} of {c['attempted']} contacts truly on three points"
    )
    print(
        f"  {'method':<8}{'real train z':>14}{'real held-out z':>17}"
        f"{'sim held-out z median [p10-p90] (mm)':>40}"
    )
    for row in doc["rows"]:
        r, s = row["real"], row["simulated"]["validation_z_mm"]

        def f(v):
            return "-" if v is None else f"{v:.3f}"

        print(
            f"  {row['method']:<8}{f(r['train_z_mm']):>14}{f(r['validation_z_mm']):>17}"
            f"{f(s['median']):>20} [{f(s['p10'])}-{f(s['p90'])}]"
        )
    print(
        f"  wrote {args.out / 'fidelity.json'}, {args.out / 'report.md'}, "
        f"{args.out / 'fidelity.png'}"
    )
    return 0
