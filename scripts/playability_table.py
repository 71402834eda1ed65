"""Playability of finished campaigns: contacts truly 3-point and validation postures held.

Reads each campaign's report.json (a campaign folder, or a study folder's ``runs/*/``) and
prints a markdown table per folder given: per run the contacts attempted, played truly on three
fingertips, the failure reasons, and the validation postures held by all three models
(nominal, calibrated, truth floor), then the totals, the per-run minimum and the runs below
issue 26's bars (95 % of contacts truly 3-point, 90 % of validation postures held by all).

    .venv/bin/python scripts/playability_table.py runs/playability_paper runs/playability_quick
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from planecal.campaign.folder import CampaignFolder

CONTACT_BAR = 0.95
"""Issue 26: at least 95 % of a run's attempted contacts truly 3-point."""
HELD_BAR = 0.90
"""Issue 26: at least 90 % of a run's validation postures held by all three models."""


def reports(folder: Path) -> list[dict]:
    """The report of a campaign folder, or of every run of a study folder (its ``runs/*``),
    read through `CampaignFolder` (which checks each record's seal)."""
    study = (folder / "runs").is_dir()
    runs = sorted((folder / "runs").iterdir()) if study else [folder]
    found = []
    for run in runs:
        report = CampaignFolder(run).report()
        if report is None:
            print(f"{run}: no finished campaign (no report), left out", file=sys.stderr)
        else:
            found.append(report)
    if not found and study:
        raise SystemExit(f"{folder}: a study folder with no finished run")
    return sorted(found, key=lambda r: r["seed"])


def row(report: dict) -> dict:
    """One run's playability figures."""
    e, v = report["experiment"], report["validation"]
    return {
        "scenario": report["scenario"]["name"],
        "seed": report["seed"],
        "attempted": e["attempted"],
        "true3": e["true_three_point"],
        "reasons": dict(e.get("failures") or {}),  # (played_failures: a part of these)
        "val_attempted": v["attempted"],
        "held": v["held_by_all"],
    }


def table(rows: list[dict]) -> str:
    """The markdown table of one scenario's runs, with totals and the runs below the bars."""
    out = [
        "| seed | contacts truly 3-point / attempted | % | failures "
        "| validation held by all / attempted | % |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        c = r["true3"] / r["attempted"] if r["attempted"] else 0.0
        h = r["held"] / r["val_attempted"] if r["val_attempted"] else 0.0
        why = ", ".join(f"{k} {n}" for k, n in sorted(r["reasons"].items())) or "-"
        out.append(
            f"| {r['seed']} | {r['true3']} / {r['attempted']} | {100 * c:.1f} | {why} | "
            f"{r['held']} / {r['val_attempted']} | {100 * h:.1f} |"
        )
    t3, ta = sum(r["true3"] for r in rows), sum(r["attempted"] for r in rows)
    th, tv = sum(r["held"] for r in rows), sum(r["val_attempted"] for r in rows)
    out.append(f"| all | {t3} / {ta} | {100 * t3 / ta:.1f} | | {th} / {tv} | {100 * th / tv:.1f} |")
    low = [
        r["seed"]
        for r in rows
        if r["true3"] < CONTACT_BAR * r["attempted"] or r["held"] < HELD_BAR * r["val_attempted"]
    ]
    out.append("")
    out.append(
        f"Runs below the bars ({CONTACT_BAR:.0%} contacts, {HELD_BAR:.0%} held): "
        + (", ".join(map(str, low)) if low else "none")
    )
    return "\n".join(out)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folders", type=Path, nargs="+", help="campaign or study folders")
    args = ap.parse_args()
    by_scenario: dict[str, list[dict]] = {}
    for folder in args.folders:
        for r in reports(folder):
            by_scenario.setdefault(r["scenario"]["name"], []).append(row(r))
    for name, rows in by_scenario.items():
        rows.sort(key=lambda r: r["seed"])
        print(f"## {name}, seeds {', '.join(str(r['seed']) for r in rows)}\n")
        print(table(rows) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
