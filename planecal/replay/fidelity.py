"""The same calibrations on the real logs and on their replays: fidelity.json, report.md, figure.

Every data set (the real logs, each seed's replayed logs) is calibrated by
`planecal.calib.logs.identify_logs.identify_from_logs`, the code path of ``planecal identify``,
with the same arguments for all: its defaults, and for each method of `METHODS` its own. The numbers
kept are the RMS after calibration of the training postures' z [mm] and of the held-out ones'
z [mm], roll and pitch [deg] (the held-out postures under the training table: ``planecal
identify``'s "held-out" line).
"""

from __future__ import annotations

import json
import os
import sys
from collections import Counter
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import numpy as np

from planecal.core.atomic import atomic_file, atomic_write_text

METHODS: dict[str, dict[str, Any]] = {
    "plane": {"method": "plane"},
    "offsets": {"method": "offsets"},
    "lm": {"method": "lm"},
    "map": {"method": "map"},
    "elastic": {"method": "map", "model": "elastic"},
}
"""Row name -> `identify_from_logs` arguments (``planecal identify --method M`` /
``--model elastic``; map's noise chosen by cross-validation, as the command's default)."""

KINEMATIC_MAP_MM = 0.4
"""Held-out z [mm] with ``map`` of the kinematic cross-check at the real posture sets (geometric
errors only, 0.01 deg encoder noise; ../shared/tools/sim_at_real_postures.py): 0.40 left,
0.37 right."""


def calibrate_one(
    side: str, train: Sequence[str], validate: Sequence[str], method: str, out_dir: str
) -> dict:
    """One data set calibrated with one method of `METHODS`: the residuals kept, or the error.

    Writes ``out_dir/calibrated.urdf`` (and compliance.json for elastic) and ``report.json``
    (what ``planecal identify --json`` prints)."""
    from planecal.calib.logs.identify_logs import identify_from_logs
    from planecal.commands._common import dumps

    out = Path(out_dir)
    try:
        r = identify_from_logs(
            chains=(side,),
            train=[Path(p) for p in train],
            validate=[Path(p) for p in validate],
            out=out / "calibrated.urdf",
            **METHODS[method],
        )
    except Exception as e:  # a data set the method cannot calibrate: kept as a missing value
        return {"error": f"{type(e).__name__}: {e}"}
    atomic_write_text(out / "identify.json", dumps(r) + "\n")  # identify_from_logs's report
    return kept_figures(r, side)


def kept_figures(report: dict, side: str) -> dict:
    """What a fidelity row keeps of ``side`` in an `identify_from_logs` report (identify.json):
    the RMS after calibration, training and held out, the method's label, the postures."""
    c = report[side]
    val = (c["validation"] or {}).get("after", {}).get("rms", {})
    return {
        "train_z_mm": c["train"]["after"]["rms"]["z_mm"],
        "validation_z_mm": val.get("z_mm"),
        "validation_roll_deg": val.get("roll_deg"),
        "validation_pitch_deg": val.get("pitch_deg"),
        "label": report["method"]["label"],
        "n_postures": c["n_postures"],
    }


def _quiet_worker() -> None:
    """Workers print nothing (their cross-validation bars would garble the parent's)."""
    from threadpoolctl import threadpool_limits

    threadpool_limits(limits=1)
    sys.stderr = open(os.devnull, "w")


def calibrate_all(
    side: str,
    datasets: dict[str, tuple[list[Path], list[Path]]],
    out: Path,
    workers: int = 1,
    progress: Callable[[str], None] | None = None,
) -> dict[str, dict[str, dict]]:
    """Every data set (label -> (train files, validation files)) with every method:
    label -> method -> `calibrate_one`'s result; each written under ``out/<label>/identify/``."""
    jobs = [(label, m) for label in datasets for m in METHODS]
    args = [
        (
            side,
            [str(p) for p in datasets[label][0]],
            [str(p) for p in datasets[label][1]],
            m,
            str(out / label / "identify" / m),
        )
        for label, m in jobs
    ]
    results: dict[str, dict[str, dict]] = {label: {} for label in datasets}
    if workers == 1:
        import contextlib
        import io

        for (label, m), a in zip(jobs, args):
            with contextlib.redirect_stderr(io.StringIO()):
                results[label][m] = calibrate_one(*a)
            if progress:
                progress(f"{label} {m}")
        return results
    with ProcessPoolExecutor(
        workers, mp_context=get_context("spawn"), initializer=_quiet_worker
    ) as ex:
        futures = [ex.submit(calibrate_one, *a) for a in args]
        for (label, m), f in zip(jobs, futures):
            results[label][m] = f.result()
            if progress:
                progress(f"{label} {m}")
    return results


def _spread(values: Sequence[float | None]) -> dict:
    v = np.array([x for x in values if x is not None], dtype=float)
    if v.size == 0:
        return {"median": None, "p10": None, "p90": None}
    return {
        "median": float(np.median(v)),
        "p10": float(np.percentile(v, 10)),
        "p90": float(np.percentile(v, 90)),
    }


def fidelity_document(
    side: str, seeds: Sequence[int], contacts: dict, results: dict[str, dict[str, dict]]
) -> dict:
    """``fidelity.json``: the chain, the seeds, the contacts, and per method the real logs'
    residuals and the simulated ones' spread over the seeds."""
    rows = []
    for m in METHODS:
        real = results["real"][m]
        sims = [results[f"seed_{s}"][m] for s in seeds]
        rows.append(
            {
                "method": m,
                "real": {
                    k: real.get(k)
                    for k in (
                        "train_z_mm",
                        "validation_z_mm",
                        "validation_roll_deg",
                        "validation_pitch_deg",
                    )
                },
                "simulated": {
                    k: _spread([r.get(k) for r in sims]) for k in ("train_z_mm", "validation_z_mm")
                },
            }
        )
    return {"chain": side, "seeds": list(seeds), "contacts": contacts, "rows": rows}


def write_json(path: Path, doc: dict) -> Path:
    """Write ``doc`` as JSON at ``path`` (atomically); the path."""
    atomic_write_text(path, json.dumps(doc, indent=2) + "\n")
    return path


def write_figure(path: Path, doc: dict, results: dict[str, dict[str, dict]]) -> Path:
    """Per method, the simulated seeds' spread as a box and the real value as a marker: train
    z and held-out z [mm], log scale."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    seeds = doc["seeds"]
    floor = FIGURE_FLOOR_MM
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.2), sharey=True)
    top = floor
    for ax, key, title in zip(
        axes, ("train_z_mm", "validation_z_mm"), ("training postures", "held-out postures")
    ):
        for i, m in enumerate(METHODS):
            got = [results[f"seed_{s}"][m].get(key) for s in seeds]
            sim = [max(v, floor) for v in got if v is not None]
            top = max([top, *sim])
            if sim:
                ax.boxplot(
                    [sim],
                    positions=[i],
                    widths=0.5,
                    whis=(0, 100),
                    medianprops={"color": "tab:blue"},
                )
                ax.scatter(
                    np.full(len(sim), i) + 0.18,
                    sim,
                    s=10,
                    color="tab:blue",
                    zorder=3,
                    label="simulated (seeds)" if i == 0 else None,
                )
            real = results["real"][m].get(key)
            if real is not None:
                real = max(real, floor)
                top = max(top, real)
                ax.scatter(
                    [i],
                    [real],
                    marker="D",
                    s=50,
                    color="tab:red",
                    zorder=4,
                    label="real TALOS" if i == 0 else None,
                )
        ax.set_xticks(range(len(METHODS)), list(METHODS))
        ax.set_yscale("log")
        ax.set_title(f"{doc['chain']} chain, {title}")
        ax.grid(True, which="both", axis="y", alpha=0.3)
    axes[0].set_ylim(0.7 * floor, 2.0 * top)  # shared by both
    axes[0].set_ylabel("z RMS after calibration [mm]")
    axes[0].axhline(KINEMATIC_MAP_MM, color="gray", ls=":", lw=1)
    axes[1].axhline(
        KINEMATIC_MAP_MM,
        color="gray",
        ls=":",
        lw=1,
        label=f"kinematic map, held out (~{KINEMATIC_MAP_MM} mm)",
    )
    axes[1].legend(fontsize=8, loc="best")
    fig.suptitle(
        f"Replay of the real logs: {len(seeds)} seed(s), "
        f"{doc['contacts']['true_three_point']} of {doc['contacts']['attempted']} "
        f"contacts truly on three points (values under {floor} mm drawn at {floor})",
        fontsize=10,
    )
    fig.tight_layout()
    with atomic_file(path) as f:
        fig.savefig(f, format="png", dpi=110)
    plt.close(fig)
    return path


FIGURE_FLOOR_MM = 0.01
"""Smallest z [mm] the figure draws (an exact fit of few postures, ~1e-13 mm, is drawn there)."""


def _fmt(v, digits: int = 2) -> str:
    return "-" if v is None else f"{v:.{digits}f}"


def report_markdown(
    doc: dict, results: dict, seed_contacts: dict[int, list[dict]], meta: dict
) -> str:
    """report.md: the table of fidelity.json, the contacts, and every posture not played."""
    side, seeds = doc["chain"], doc["seeds"]
    lines = [
        f"# Replay of the real TALOS logs: {side} chain",
        "",
        f"Scenario `{meta['scenario']}`, seeds {', '.join(map(str, seeds))}; train "
        f"{', '.join(meta['train'])}; held out {', '.join(meta['validate'])}. "
        f"Effort limits x {meta['effort_scale']:g} (1: the URDF's). "
        f"Wall time {meta['wall_s']:.0f} s ({meta['workers']} worker(s)).",
        "",
        "Each logged posture (all 32 joints) played in MuJoCo on the seeded true robot "
        "(geometric errors only) through the certified motion and the admittance loop, on "
        "the table fitted to the logs' nominal contact frames plus the truth's plane "
        "error; the recorded encoders calibrated by `planecal identify`'s code path, as "
        "the real logs are.",
        "",
        "| method | real train z [mm] | real held-out z [mm] | real held-out roll / pitch "
        "[deg] | simulated train z [mm] median [p10-p90] | simulated held-out z [mm] "
        "median [p10-p90] |",
        "|---|---|---|---|---|---|",
    ]
    for row in doc["rows"]:
        r, s = row["real"], row["simulated"]

        def cell(d):
            return f"{_fmt(d['median'], 3)} [{_fmt(d['p10'], 3)}-{_fmt(d['p90'], 3)}]"

        lines.append(
            f"| {row['method']} | {_fmt(r['train_z_mm'])} | "
            f"{_fmt(r['validation_z_mm'])} | {_fmt(r['validation_roll_deg'])} / "
            f"{_fmt(r['validation_pitch_deg'])} | {cell(s['train_z_mm'])} | "
            f"{cell(s['validation_z_mm'])} |"
        )
    if "real_played" in results:
        n = next(
            (r["n_postures"] for r in results["real_played"].values() if "n_postures" in r),
            {"train": "?", "validation": "?"},
        )
        lines += [
            "",
            "The same comparison on the same design: the real logs restricted to the "
            f"postures every seed's replay recorded ({n['train']} train, "
            f"{n['validation']} held out; `real_played/`):",
            "",
            "| method | real (played postures) train z [mm] | held-out z [mm] | held-out "
            "roll / pitch [deg] | simulated held-out z [mm] median |",
            "|---|---|---|---|---|",
        ]
        for row in doc["rows"]:
            r = results["real_played"][row["method"]]
            lines.append(
                f"| {row['method']} | {_fmt(r.get('train_z_mm'))} | "
                f"{_fmt(r.get('validation_z_mm'))} | "
                f"{_fmt(r.get('validation_roll_deg'))} / "
                f"{_fmt(r.get('validation_pitch_deg'))} | "
                f"{_fmt(row['simulated']['validation_z_mm']['median'], 3)} |"
            )
    lines += [
        "",
        f"Kinematic cross-check (projection onto the true contact manifold, no "
        f"physics, all logged postures): `map` about {KINEMATIC_MAP_MM} mm held out.",
        "",
        "![fidelity](fidelity.png)",
        "",
    ]
    errors = [
        (label, m, r["error"])
        for label, rs in results.items()
        for m, r in rs.items()
        if "error" in r
    ]
    if errors:
        lines += ["Calibrations that failed (missing values above):", ""]
        lines += [f"- {label} `{m}`: {e}" for label, m, e in errors]
        lines.append("")
    c = doc["contacts"]
    lines += [
        "## Contacts",
        "",
        f"{c['attempted']} attempted over {len(seeds)} seed(s), "
        f"{sum(x['success'] for v in seed_contacts.values() for x in v)} recorded, "
        f"{c['true_three_point']} truly on three fingertips.",
        "",
        "| seed | attempted | recorded (train / held out) | failures by reason |",
        "|---|---|---|---|",
    ]
    for s, cs in seed_contacts.items():
        ok = [x for x in cs if x["success"]]
        fail = Counter(x["reason"] for x in cs if not x["success"])
        lines.append(
            f"| {s} | {len(cs)} | {len(ok)} ({sum(x['role'] == 'train' for x in ok)} / "
            f"{sum(x['role'] == 'validation' for x in ok)}) | "
            f"{', '.join(f'{k} {v}' for k, v in sorted(fail.items())) or '-'} |"
        )
    lines += [
        "",
        "## Postures not played",
        "",
        "| log | row | spot | seeds | reason | detail (first seed) |",
        "|---|---|---|---|---|---|",
    ]
    by_posture: dict[tuple, list] = {}
    for s, cs in seed_contacts.items():
        for x in cs:
            if not x["success"]:
                by_posture.setdefault((Path(x["file"]).name, x["file_row"], x["label"]), []).append(
                    (s, x)
                )
    for (f, row, label), xs in sorted(by_posture.items()):
        reasons = sorted({x["reason"] for _, x in xs})
        lines.append(
            f"| {f} | {row} | {label} | {', '.join(str(s) for s, _ in xs)} | "
            f"{', '.join(reasons)} | {xs[0][1]['detail']} |"
        )
    if not by_posture:
        lines.append("| - | - | - | - | every logged posture was played | - |")
    moved = {
        (Path(x["file"]).name, x["file_row"]): x["idle_joints_moved_deg"]
        for cs in seed_contacts.values()
        for x in cs
        if x.get("idle_joints_moved_deg")
    }
    if moved:
        lines += [
            "",
            f"Idle joints brought inside their URDF limits (the other arm, the head; "
            f"{len(moved)} postures): "
            + "; ".join(
                f"{f} row {r}: "
                + ", ".join(f"{j} {a:.1f} -> {b:.1f} deg" for j, (a, b) in d.items())
                for (f, r), d in sorted(moved.items())
            )
            + ".",
        ]
    return "\n".join(lines) + "\n"
