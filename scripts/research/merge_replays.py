"""One fidelity.json from `planecal replay` runs of the same chain and scenario on other seeds.

    .venv/bin/python scripts/research/merge_replays.py OUT runs/lab10_right runs/lab10_right_b

A replay writes its fidelity.json over the seeds it was given; two runs on disjoint seeds (run
one after the other when one run would not finish in time) are merged here from each seed's
calibrations (``seed_N/identify/<method>/identify.json``, what `calibrate_one` kept) and the
first run's real logs, with the replay's own `fidelity_document` (the same medians and
percentiles). ``OUT/fidelity.json`` is what `scripts/fidelity_table.py` reads.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from planecal.replay.fidelity import METHODS, fidelity_document, kept_figures, write_json


def kept(report: Path, side: str) -> dict:
    """What `planecal.replay.fidelity.calibrate_one` keeps of one identify.json."""
    if not report.exists():
        return {"error": "no calibration"}
    return kept_figures(json.loads(report.read_text()), side)


def main(out: str, folders: list[str]) -> None:
    missing = [f for f in folders if not (Path(f) / "fidelity.json").is_file()]
    if missing:
        raise SystemExit(
            f"merge_replays: no fidelity.json in {', '.join(missing)} (a replay's --out)"
        )
    docs = [json.loads((Path(f) / "fidelity.json").read_text()) for f in folders]
    side = docs[0]["chain"]
    if any(d["chain"] != side for d in docs):
        raise SystemExit("merge_replays: the runs are of different chains")
    seeds = [s for d in docs for s in d["seeds"]]
    if len(set(seeds)) != len(seeds):
        raise SystemExit(f"merge_replays: the runs share seeds {sorted(seeds)}")
    results: dict[str, dict[str, dict]] = {"real": {}}
    for m in METHODS:
        results["real"][m] = kept(
            Path(folders[0]) / "real" / "identify" / m / "identify.json", side
        )
    for f, d in zip(folders, docs):
        for s in d["seeds"]:
            results[f"seed_{s}"] = {
                m: kept(Path(f) / f"seed_{s}" / "identify" / m / "identify.json", side)
                for m in METHODS
            }
    contacts = {k: sum(d["contacts"][k] for d in docs) for k in ("attempted", "true_three_point")}
    Path(out).mkdir(parents=True, exist_ok=True)
    write_json(Path(out) / "fidelity.json", fidelity_document(side, seeds, contacts, results))


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", help="folder for the merged fidelity.json")
    ap.add_argument("runs", nargs="+", help="planecal replay --out folders, disjoint seeds")
    args = ap.parse_args()
    main(args.out, args.runs)
