"""Re-verify every candidate of a pool file independently (calib contact model + MuJoCo).

Checks each row's contact frame on the plane at its target (<= 1e-6 m / rad, with the
calibration's own chain model), both soles at the standing placement, the CoM margin, joint
margins and the minimum clearance (MuJoCo's own kinematics and collision detection), against the
margins of the scenario that made it; with ``--motions N``, every N-th row's motion is
re-certified by the reference certificate (every pair exact at every sample, ~1 s a row), which
must not refuse what the generator's fast one accepted. Exit 1 if any row fails.

    .venv/bin/python scripts/verify_pool.py runs/paper/pool.npz [--scenario scenarios/paper.toml]
        [--motions N]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from planecal.calib.design.pool import load_pool
from planecal.scenario import load_scenario
from planecal.sim.candidates.verify import verify_motions, verify_pool

_HERE = Path(__file__).parent


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("pool", help="pool.npz")
    p.add_argument("--scenario", default=str(_HERE.parent / "scenarios" / "paper.toml"))
    p.add_argument(
        "--motions",
        type=int,
        default=0,
        metavar="N",
        help="re-certify every N-th row's motion with the reference certificate (0: none)",
    )
    args = p.parse_args()
    if args.motions < 0:
        print(f"--motions must be 0 (none) or a positive stride, not {args.motions}")
        return 2
    pool = load_pool(args.pool)
    cfg = load_scenario(args.scenario).candidates
    t0 = time.perf_counter()
    rep = verify_pool(pool, cfg)
    out = rep.to_json_dict()
    if args.motions:
        rows = range(0, len(pool), args.motions)
        failed = verify_motions(pool, cfg, rows)
        out["motions"] = {"rows": len(rows), "refused": len(failed), "failures": failed[:50]}
        out["ok"] = out["ok"] and not failed
    out["per_chain"] = {s: int((pool.chain == s).sum()) for s in sorted(set(pool.chain.tolist()))}
    out["seconds"] = time.perf_counter() - t0
    print(json.dumps(out, indent=2))
    return 0 if out["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
