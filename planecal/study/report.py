"""DIR/report.md of a study: per grid cell, medians and spreads over the seeds, with figures."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from planecal.calib.estimation.consistency import nees_band
from planecal.campaign.report.markdown import image, num, pct, plural, table
from planecal.core.atomic import atomic_write_text
from planecal.study.spec import Study

NEES_BAND = 0.95
"""Central probability of the chi2 band the NEES is judged against."""


def _consistent(rows: list[dict]) -> str:
    """k/n: runs whose covariance check (bootstrap, no truth) reads consistent, of those with
    one."""
    judged = [
        r["covariance_consistent"] for r in rows if r.get("covariance_consistent") is not None
    ]
    return f"{sum(judged)}/{len(judged)}" if judged else num(None)


def nees_inside(rows: list[dict]) -> tuple[int, int]:
    """(runs whose NEES is inside its chi2 95 % band, runs with a NEES)."""
    judged = [r for r in rows if r.get("nees") is not None and r.get("dof")]
    inside = sum(
        lo <= r["nees"] <= hi for r in judged for lo, hi in [nees_band(r["dof"], NEES_BAND)]
    )
    return inside, len(judged)


def cell_label(study: Study, row: dict) -> str:
    """The grid cell of ``row`` as short ``key=value`` pairs ("all" without a grid)."""
    if not study.grid:
        return "all"
    return ", ".join(f"{k.rsplit('.', 1)[-1]}={row[k]}" for k in study.grid)


def _values(rows, f) -> np.ndarray:
    out = []
    for r in rows:
        try:
            v = f(r)
        except (TypeError, ZeroDivisionError, KeyError):
            v = None
        out.append(np.nan if v is None else float(v))
    return np.array(out, dtype=float)


def _spread(x: np.ndarray) -> str:
    """Median [min, max] of the finite values."""
    x = x[np.isfinite(x)]
    if not len(x):
        return num(None)
    return f"{num(np.median(x), '.3g')} [{num(x.min(), '.3g')}, {num(x.max(), '.3g')}]"


def write_study_report(
    out: Path, study: Study, rows: list[dict], heavy_lost: list[str] | tuple = ()
) -> Path:
    """report.md and figures/ in ``out`` from the rows (errors and lost runs listed apart);
    ``heavy_lost``: the finished runs whose heavy files died with their node."""
    from planecal.plots.study import nees_figure, ratio_figure, success_time_figure

    out = Path(out)
    ok = [r for r in rows if r["status"] == "ok"]
    cells: dict[str, list[dict]] = {}
    for r in rows:  # cell order as the study's grid
        cells.setdefault(cell_label(study, r), [])
    for r in ok:
        cells[cell_label(study, r)].append(r)
    labels = list(cells)
    groups = list(cells.values())

    def per_cell(f):
        return [_values(g, f) for g in groups]

    ratio = per_cell(lambda r: r["z_over_truth_floor"])
    gain = per_cell(lambda r: r["validation_nominal_z_mm"] / r["validation_calibrated_z_mm"])
    nees = per_cell(lambda r: r["nees"])
    dof = per_cell(lambda r: r["dof"])
    seconds = per_cell(lambda r: r["total_s"])
    campaign = study.kind == "campaign"
    success = (
        per_cell(lambda r: 100 * r["contacts_succeeded"] / r["contacts_attempted"])
        if campaign
        else None
    )
    inside, judged = nees_inside(ok)
    fig_dir = out / "figures"
    if ok:
        ratio_figure(fig_dir / "ratios.png", labels, ratio, gain)
        dofs = sorted({int(r["dof"]) for r in ok if r.get("dof")})
        nees_figure(
            fig_dir / "nees.png",
            labels,
            nees,
            dof,
            {d: nees_band(d, NEES_BAND) for d in dofs},
            inside / judged if judged else 0.0,
        )
        success_time_figure(fig_dir / "success_time.png", labels, success, seconds)

    n_err = sum(r["status"] == "error" for r in rows)
    n_lost = sum(r["status"] == "lost" for r in rows)
    md = [f"# Study `{study.name}`", ""]
    if study.description:
        md += [study.description, ""]
    what = (
        f"campaigns of scenario `{study.campaign_scenario().name}` "
        f"({study.campaign_scenario().path})"
        if campaign
        else "synthetic round trips (`planecal roundtrip`: exact contacts, no MuJoCo)"
    )
    md += [
        f"- kind: {study.kind}, {what}",
        f"- seeds: {', '.join(map(str, study.seeds))}"
        if len(study.seeds) <= 20
        else f"- seeds: {study.seeds[0]} to {study.seeds[-1]} ({len(study.seeds)})",
        *(f"- grid `{k}`: {', '.join(map(str, v))}" for k, v in study.grid.items()),
        f"- runs: {len(rows)}; finished {len(ok)}, raised {n_err}, lost {n_lost}",
        "- rows: `results.csv`, `results.json`; each run in `runs/<run_id>/`",
        *(
            [
                f"- heavy files lost with their node: {plural(len(heavy_lost), 'run')} "
                f"({', '.join(heavy_lost[:5])}{', ...' if len(heavy_lost) > 5 else ''}; "
                "their rows stand, their `run.json` says so)"
            ]
            if heavy_lost
            else []
        ),
        "",
    ]
    if judged:
        md += [
            f"**NEES coverage**: {inside} of {judged} runs ({pct(inside / judged)}) inside "
            f"the chi2 {100 * NEES_BAND:.0f} % band of their degrees of freedom.",
            "",
        ]
    md += [
        "## Per grid cell",
        "",
        "median [min, max] over the finished runs of the cell."
        + (
            ""
            if campaign
            else " Round trips: validation z is the held-out RMS of z; there "
            "is no true-model floor (exact contacts)."
        ),
        "",
    ]
    head = [
        "cell",
        "runs",
        "calibrated / floor",
        "nominal / calibrated",
        "calibrated z [mm]",
        "NEES",
        "NEES in band",
        "covariance consistent",
        "success [%]",
        "time [s]",
    ]
    body = []
    for label, g, rt, gn, nz, sc, tm in zip(
        labels, groups, ratio, gain, nees, success or [np.array([])] * len(groups), seconds
    ):
        i, n = nees_inside(g)
        body.append(
            [
                label,
                len(g),
                _spread(rt),
                _spread(gn),
                _spread(_values(g, lambda r: r["validation_calibrated_z_mm"])),
                _spread(nz),
                f"{i}/{n}",
                _consistent(g),
                _spread(sc) if campaign else num(None),
                _spread(tm),
            ]
        )
    md += table(head, body)
    md += [
        "## Figures",
        "",
        *image(out, "figures/ratios.png", "calibrated / floor and nominal / calibrated"),
        *image(out, "figures/nees.png", "NEES against the chi2 95 % band"),
        *image(
            out,
            "figures/success_time.png",
            "contact success and time per run" if campaign else "time per run",
        ),
    ]
    failed = [r for r in rows if r["status"] != "ok"]
    if failed:
        md += [
            f"## Failed runs ({plural(len(failed), 'run')})",
            "",
            *table(
                ["run", "status", "error"],
                [[r["run_id"], r["status"], str(r.get("error", ""))[:200]] for r in failed],
            ),
        ]
    path = out / "report.md"
    atomic_write_text(path, "\n".join(md) + "\n")
    return path
