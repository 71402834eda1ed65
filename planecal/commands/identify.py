"""``planecal identify``: calibrate from recorded joint logs of table contacts (a real robot's)."""

from __future__ import annotations

import argparse
import math

from planecal.commands._common import (
    add_chains_argument,
    add_quiet_argument,
    finite_float,
    input_file,
    int_at_least,
    output_file,
    print_json,
)
from planecal.core.errors import PlanecalError


def noise_arg(text: str) -> tuple[str, float | None]:
    """``cv``, ``contact:MM`` or ``encoder:DEG`` -> (kind, sigma [m and rad | rad] or None)."""
    if text == "cv":
        return "cv", None
    kind, _, value = text.partition(":")
    scale = {"contact": 1e-3, "encoder": math.radians(1.0)}.get(kind)
    try:
        v = float(value)
    except ValueError:
        v = float("nan")
    if scale is None or not math.isfinite(v) or v <= 0:
        raise argparse.ArgumentTypeError(
            f"invalid noise {text!r}; valid: cv, contact:MM (e.g. contact:2), encoder:DEG "
            "(e.g. encoder:0.1)"
        )
    return kind, v * scale


def add_parser(sub) -> None:
    """Add ``planecal identify`` to the subcommands ``sub``."""
    p = sub.add_parser(
        "identify",
        help="calibrate from recorded joint logs (CSV) of table contacts",
        description="Calibrate TALOS from joint logs of 3-point table contacts: fit each chain's "
        "table plane to its nominal contact frames, identify the geometric "
        "parameters, report residuals before/after on train and held-out logs, and "
        "write the calibrated URDF.",
    )
    add_chains_argument(p, required=True)
    p.add_argument(
        "--train",
        nargs="+",
        type=input_file("log"),
        required=True,
        metavar="FILE",
        help="joint logs to calibrate from",
    )
    p.add_argument(
        "--validate",
        nargs="+",
        type=input_file("log"),
        default=[],
        metavar="FILE",
        help="held-out joint logs to validate on",
    )
    p.add_argument(
        "--method",
        choices=("map", "lm", "offsets", "plane"),
        default="map",
        help="map: all parameters with the error model's prior (default); lm: least "
        "squares on the resolved base parameters; offsets: joint offsets only; "
        "plane: the nominal robot (table and contact frame only)",
    )
    p.add_argument(
        "--weighting",
        choices=("gls", "unweighted"),
        default="gls",
        help="lm, offsets, plane: gls (default) or the paper's unweighted sum",
    )
    p.add_argument(
        "--noise",
        type=noise_arg,
        default=None,
        metavar="SPEC",
        help="map: cv (default: chosen by K-fold cross-validation on the training "
        "postures), contact:MM or encoder:DEG",
    )
    p.add_argument(
        "--cv-folds",
        type=int_at_least(2, "a fold holds out part of the postures"),
        default=5,
        metavar="K",
        help="folds of the cross-validation, at least 2 (default: 5)",
    )
    p.add_argument(
        "--table-height",
        type=finite_float,
        default=0.70,
        metavar="M",
        help="initial guess of the table height above the floor [m] (default: 0.70)",
    )
    p.add_argument(
        "--contact-depth",
        type=finite_float,
        default=0.16,
        metavar="M",
        help="guess of the contact plane's depth below the tool frame [m] "
        "(default: 0.16; only its sum with the table height is identifiable)",
    )
    p.add_argument(
        "--out",
        type=output_file,
        required=True,
        metavar="FILE.urdf",
        help="calibrated URDF to write (its folder is made if need be)",
    )
    p.add_argument(
        "--model",
        choices=("geometric", "elastic", "loaded"),
        default="geometric",
        help="geometric (default); elastic: the hips' flexibility too (two "
        "compliances per leg, loads from gravity alone: the logs hold no "
        "forces); loaded: elastic plus the compliance of joint groups under their "
        "static torques (gravity, the contact force, the floor), the groups chosen "
        "by cross-validation on the training logs (9x slower); elastic and loaded "
        "write compliance.json beside the URDF",
    )
    p.add_argument(
        "--contact-force",
        type=finite_float,
        default=None,
        metavar="N",
        help="--model loaded: the hand's normal force on the table while recording [N] "
        "(default: 30, LAAS's supervisor)",
    )
    add_quiet_argument(p, "no progress bar (there is none either when stderr is not a terminal)")
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.set_defaults(run=run)


def run(args) -> int:
    """Run ``planecal identify``; returns its exit status."""
    from planecal.calib.logs.identify_logs import identify_from_logs

    if args.noise is not None and args.method != "map":
        raise PlanecalError("--noise applies to --method map only")
    if args.method == "map" and args.weighting != "gls":
        raise PlanecalError("--method map weighs the data by its noise model; drop --weighting")
    if args.contact_force is not None and args.model != "loaded":
        raise PlanecalError("--contact-force applies to --model loaded only")
    if args.contact_force is not None and args.contact_force < 0:
        raise PlanecalError(f"--contact-force must be >= 0 N; got {args.contact_force:g}")
    report = identify_from_logs(
        chains=args.chains,
        train=args.train,
        validate=args.validate,
        method=args.method,
        weighting=args.weighting,
        noise=args.noise or ("cv", None),
        folds=args.cv_folds,
        table_height_m=args.table_height,
        contact_depth_m=args.contact_depth,
        out=args.out,
        model=args.model,
        quiet=args.quiet,
        **({} if args.contact_force is None else {"contact_force_n": args.contact_force}),
    )
    if args.json:
        print_json(report)
    else:
        _print_text(report)
    return 0


def _print_text(r: dict) -> None:
    from planecal.calib.estimation.plane_error import PlaneError

    ident = r["identification"]
    sel = r["method_selection"]
    how = (
        f", chosen by {sel['folds']}-fold cross-validation on the training postures" if sel else ""
    )
    print(
        f"calibration from logs: chains {', '.join(r['chains'])}, method "
        f"{r['method']['label']}{how}"
    )
    print(
        f"  {ident['n_estimated']} parameters estimated, LM {ident['iterations']} iterations "
        f"({ident['reason']}), condition number {ident['condition_number']:.3g}"
    )
    for side in r["chains"]:
        c = r[side]
        off, tilt = (
            c["plane_initialisation"]["height_offset_mm"],
            c["plane_initialisation"]["tilt_deg"],
        )
        print(
            f"  {side} chain: {c['n_postures']['train']} train, "
            f"{c['n_postures']['validation']} held-out postures; the initial table guess was "
            f"{abs(off):.1f} mm {'above' if off < 0 else 'below'} and {tilt:.2f} deg tilted "
            "from the plane fitted to the nominal contact frames"
        )
        print(
            f"    {'RMS before -> after':<26}"
            + "".join(f"{h:>20}" for h in ("z [mm]", "roll [deg]", "pitch [deg]"))
        )
        rows = [
            ("train", c["train"]),
            ("held-out", c["validation"]),
            ("held-out, table refitted", c["validation_table_refitted"]),
        ]
        for label, d in rows:
            if d is None:
                continue
            cells = [
                f"{d['before']['rms'][k]:8.3f} -> {d['after']['rms'][k]:7.3f}"
                for k in PlaneError.KEYS
            ]
            print(f"    {label:<26}" + "".join(f"{x:>20}" for x in cells))
    if r.get("model") == "loaded":
        groups = ", ".join(r["joint_groups"]) or "none (the hips alone)"
        print(
            f"  joint groups chosen by cross-validation: {groups} (contact force "
            f"{r['contact_force_n']:g} N)"
        )
    for name, a in (r.get("compliance") or {}).items():
        k, sk = a["estimate_nm_per_rad"], a["std_nm_per_rad"]
        k_text = "rigid (compliance <= 0)" if k is None else f"{k:.0f} N m/rad"
        std_text = "" if sk is None else f" (std {sk:.0f})"
        print(
            f"  {name}: stiffness {k_text}{std_text}, compliance "
            f"{a['compliance_rad_per_nm']:.3g} +- {a['compliance_std_rad_per_nm']:.2g} rad/(N m)"
        )
    print(
        f"  wrote {r['urdf']}" + (f" and {r['compliance_json']}" if "compliance_json" in r else "")
    )
