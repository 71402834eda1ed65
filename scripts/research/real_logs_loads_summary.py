"""Summary of `real_logs_loads.py` runs: per chain, each model's CV score and held-out z over
the fold seeds, the model the cross-validation picks at each seed, and how far a held-out
difference from today's elastic model is from the sampling noise of 9 held-out postures.

    .venv/bin/python scripts/research/real_logs_loads_summary.py runs/realcal/seed*.json
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

BASELINE = "elastic (hips, gravity rule)"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", type=Path)
    ap.add_argument("--fit", default=None, help="only rows of this fit (e.g. left, left+right)")
    args = ap.parse_args()
    rows = [r for p in args.runs for r in json.loads(p.read_text())]
    for r in rows:
        r.setdefault("fit", r["chain"])
    if args.fit:
        rows = [r for r in rows if r["fit"] == args.fit]
    rng = np.random.default_rng(0)
    for chain in dict.fromkeys(r["chain"] for r in rows):
        mine = [r for r in rows if r["chain"] == chain]
        seeds = sorted({r["seed"] for r in mine})
        models = list(dict.fromkeys(r["model"] for r in mine))
        at = {(r["model"], r["seed"]): r for r in mine}
        print(f"\n## {chain} (fits: {', '.join(sorted({r['fit'] for r in mine}))})")
        print("| model | " + " | ".join(f"seed {s}: CV / held z" for s in seeds) + " |")
        for m in models:
            cells = []
            for s in seeds:
                r = at.get((m, s))
                cells.append(f"{r['cv_score']:.3f} / {r['held_out']['z_mm']:.2f}" if r else "")
            print(f"| {m} | " + " | ".join(cells) + " |")
        for s in seeds:
            cands = [at[(m, s)] for m in models if (m, s) in at and m != "geometric"]
            pick = min(cands, key=lambda r: r["cv_score"])
            print(
                f"seed {s}: CV picks {pick['model']!r} ({pick['noise']}), held-out z "
                f"{pick['held_out']['z_mm']:.2f} mm, mean {pick['held_out_mean_z_mm']:+.2f}, "
                f"std {pick['held_out_z_std_mm']:.2f}, LOO re-registered "
                f"{pick['held_out_z_loo_reregistered_mm']:.2f}"
            )
        base = next((at[(BASELINE, s)] for s in seeds if (BASELINE, s) in at), None)
        if base is None or "held_out_z_mm_each" not in base:
            continue
        zb = np.asarray(base["held_out_z_mm_each"])
        print(f"paired bootstrap against {BASELINE} seed {base['seed']} (RMS z difference, 90 %):")
        for m in models:
            r = next((at[(m, s)] for s in seeds if (m, s) in at), None)
            if r is None or "held_out_z_mm_each" not in r or m == BASELINE:
                continue
            z = np.asarray(r["held_out_z_mm_each"])
            idx = rng.integers(0, len(z), size=(4000, len(z)))
            d = np.sqrt((z[idx] ** 2).mean(1)) - np.sqrt((zb[idx] ** 2).mean(1))
            lo, hi = np.percentile(d, [5, 95])
            rms = np.sqrt(np.mean(z**2)) - np.sqrt(np.mean(zb**2))
            print(f"  {m}: {rms:+.2f} mm [{lo:+.2f}, {hi:+.2f}]")


if __name__ == "__main__":
    main()
