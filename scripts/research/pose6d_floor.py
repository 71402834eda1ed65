"""Is a campaign's 6D hand-pose error its identifiability floor? (issue 28)

For finished campaign folders: the 6D error its calibration leaves with perfect data (what the
table's base parameters cannot carry back through the prior remap of its truth, seen at random
in-limit postures, first order; `planecal.calib.model.plane_sets.perfect_data_pose_floor`) beside
the calibrated model's measured `validation.pose6d` mean errors.

Usage: ``.venv/bin/python scripts/research/pose6d_floor.py runs/quick [runs/other ...]``
"""

from __future__ import annotations

import argparse

from planecal import calib
from planecal.campaign import CampaignFolder
from planecal.config import BenchConfig, TruthConfig
from planecal.core.machine import machine_line


def main() -> None:
    """Print one line per campaign and chain."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("folders", nargs="+")
    args = p.parse_args()
    print(machine_line())
    for path in args.folders:
        folder = CampaignFolder(path)
        rep = folder.require(folder.report(), "report.json")
        truth = folder.require(folder.truth, "stages/truth.json").errors
        tables = rep["scenario"]["tables"]
        bench = BenchConfig(**tables.get("bench", {})).bench()
        sigmas = TruthConfig(**tables.get("truth", {})).error_sigmas()
        for side in ("left", "right"):
            model = calib.build_model(bench, (side,))
            base = calib.analyse(model)
            floor = calib.perfect_data_pose_floor(
                model, base, sigmas, truths=[truth.vector(model.space)], n_per_chain=200
            )
            cal = rep["validation"]["pose6d"][side]["calibrated"]
            print(
                f"{path} seed {rep['seed']} {side}: floor {floor['position_mm']:.2f} mm "
                f"{floor['rotation_deg']:.3f} deg; calibrated {cal['position_mm_mean']:.2f} mm "
                f"{cal['rotation_deg_mean']:.3f} deg"
            )


if __name__ == "__main__":
    main()
