"""``planecal roundtrip``: synthetic identification round trip against a known truth."""

from __future__ import annotations

import math
from pathlib import Path

from planecal.commands._common import (
    add_chains_argument,
    add_quiet_argument,
    dumps,
    float_within,
    output_dir,
    positive_int,
    print_json,
    seed_arg,
)

MAX_NOISE_DEG = 5.0
"""The largest encoder noise [deg], as a scenario's ``[experiment] encoder_sigma_deg``."""


def add_parser(sub) -> None:
    """Add ``planecal roundtrip`` to the subcommands ``sub``."""
    p = sub.add_parser(
        "roundtrip",
        help="inject errors, synthesise ideal contacts, identify, compare",
        description="Synthetic round trip of the calibration core (no physics): seeded injected "
        "errors, exact contacts of the true model, encoder noise, GLS "
        "Levenberg-Marquardt with the nominal model, held-out validation.",
    )
    add_chains_argument(p, help="left, right or both (default: both)")
    p.add_argument(
        "--train",
        type=positive_int,
        default=41,
        metavar="N",
        help="training contacts per chain (default: 41, the paper's IROC count)",
    )
    p.add_argument(
        "--validation",
        type=positive_int,
        default=9,
        metavar="N",
        help="held-out contacts per chain (default: 9, as the paper)",
    )
    p.add_argument(
        "--noise-deg",
        type=float_within(0.0, MAX_NOISE_DEG, "deg"),
        default=0.05,
        help=f"encoder noise standard deviation [deg], in [0, {MAX_NOISE_DEG:g}] (default: 0.05)",
    )
    p.add_argument(
        "--weighting",
        choices=("gls", "unweighted"),
        default="gls",
        help="gls: inverse propagated covariance (default); unweighted: the paper's",
    )
    p.add_argument(
        "--seed",
        type=seed_arg,
        default=0,
        help="seed of the injected errors, the postures and the encoder noise, an "
        "integer in [0, 2**32) (default: 0)",
    )
    add_quiet_argument(p, "no progress output (the round trip shows none)")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.add_argument(
        "--out",
        type=output_dir,
        metavar="DIR",
        help="also write roundtrip.json, nominal.urdf, truth.urdf and calibrated.urdf "
        "(each with <side>_contact links) into DIR",
    )
    p.set_defaults(run=run)


def run(args) -> int:
    """Run ``planecal roundtrip``; returns its exit status."""
    from planecal.calib.estimation.roundtrip import round_trip
    from planecal.calib.model.noise import NoiseModel

    rt = round_trip(
        seed=args.seed,
        n_train=args.train,
        n_validation=args.validation,
        noise=NoiseModel(encoder_sigma_rad=math.radians(args.noise_deg)),
        chains=args.chains,
        weighting=args.weighting,
    )
    d = rt.to_json_dict()
    if args.out:
        _write_outputs(args.out, rt, d, args.chains)
    if args.json:
        print_json(d)
        return 0
    ident = d["identification"]
    print(
        f"synthetic round trip: chains {', '.join(args.chains)}, {args.train} train + "
        f"{args.validation} held-out contacts per chain, encoder noise {args.noise_deg} deg, "
        f"seed {args.seed}"
    )
    print(
        f"  base parameters {d['n_base']}, LM {ident['iterations']} iterations "
        f"({ident['reason']}), condition number {ident['condition_number']:.3g}"
    )
    rows = [
        ("train", ident["residuals"]["before"]["all"], ident["residuals"]["after"]["all"]),
        ("held-out", d["validation"]["before"], d["validation"]["after"]),
    ]
    print(f"  {'RMS':<10}{'z [mm]':>18}{'roll [deg]':>20}{'pitch [deg]':>20}")
    for label, b, a in rows:
        cells = [
            f"{b['rms'][k]:8.3f} -> {a['rms'][k]:7.3f}" for k in ("z_mm", "roll_deg", "pitch_deg")
        ]
        print(f"  {label:<10}" + "".join(f"{c:>20}" for c in cells))
    rec = d["recovery"]
    print(
        f"  recovery: NEES {rec['nees']:.1f} for {rec['dof']} degrees of freedom "
        f"(expected {rec['dof']} +- {math.sqrt(2 * rec['dof']):.0f})"
    )
    return 0


def _write_outputs(out: Path, rt, d: dict, chains) -> None:
    """All four files or none: written into a staging folder inside ``out``, moved together."""
    from planecal.core.atomic import atomic_write_text, staged_folder
    from planecal.models import Bench
    from planecal.models.urdf import write_urdf

    contact = {s: Bench().contact_in_tool(s) for s in chains}
    full = dict(d, truth=rt.truth.to_json_dict(), identified=rt.result.to_json_dict())
    with staged_folder(out) as stage:
        write_urdf(stage / "nominal.urdf", None, contact, robot_name="talos_nominal")
        write_urdf(stage / "truth.urdf", rt.truth, contact, robot_name="talos_truth")
        write_urdf(
            stage / "calibrated.urdf", rt.result.errors, contact, robot_name="talos_calibrated"
        )
        atomic_write_text(stage / "roundtrip.json", dumps(full) + "\n")
