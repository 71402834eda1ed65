"""Attribution of the real gap: `planecal replay` with each talos_lab effect alone, and all.

Each variant is ``scenarios/talos_lab.toml`` with every effect at 0 but the named ones (the
effort scale is kept in every variant: without it the real postures do not play). Writes
``OUT/<chain>_<variant>/`` (the replay's folders) and ``OUT/attribution.json``, and prints one
row per chain, variant and method: the simulated held-out and training z RMS medians.

    .venv/bin/python scripts/attribute_talos_lab.py --out runs/attr --chains left --seeds 0
"""

from __future__ import annotations

import argparse
import json
import re
import tempfile
import time
from pathlib import Path

REAL = Path(__file__).resolve().parents[3] / "shared/reference/talos_real_contacts"
EFFECTS = {
    "hip_flex": ("hip_flex_stiffness_nm_per_rad",),
    "legs": ("leg_compliance_nm_per_rad",),
    "torso": ("torso_compliance_nm_per_rad",),
    "arms": ("arm_compliance_nm_per_rad",),
    "contact_force": ("contact_force_n",),
    "session_table": ("session_table_z_sigma_mm", "session_table_tilt_sigma_deg"),
    "encoder_cyclic": ("encoder_cyclic_deg",),
}
VARIANTS = {
    "rigid": (),
    **{k: (k,) for k in EFFECTS},
    "all": tuple(EFFECTS),
    "compliance_15n": ("hip_flex", "legs", "torso", "arms"),
}
"""Variant -> the effects left on ("rigid": none, the effort scale alone)."""


def variant_text(text: str, on: tuple[str, ...]) -> str:
    """The scenario text with every effect key not in ``on`` set to 0."""
    for effect, keys in EFFECTS.items():
        if effect in on:
            continue
        for k in keys:
            text, n = re.subn(rf"^{k} = .*$", f"{k} = 0.0", text, flags=re.M)
            assert n == 1, k
    return text


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scenario", type=Path, default=Path("scenarios/talos_lab.toml"))
    p.add_argument("--real", type=Path, default=REAL)
    p.add_argument("--chains", nargs="+", default=["left", "right"])
    p.add_argument("--variants", nargs="+", default=["rigid", "hip_flex", "legs", "torso", "arms"])
    p.add_argument("--seeds", type=int, nargs="+", default=[0])
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--out", type=Path, required=True)
    a = p.parse_args()

    from planecal.replay.run import run_replay

    text = a.scenario.read_text()
    a.out.mkdir(parents=True, exist_ok=True)
    rows = []
    for chain in a.chains:
        for v in a.variants:
            with tempfile.TemporaryDirectory() as tmp:
                path = Path(tmp) / f"talos_lab_{v}.toml"
                path.write_text(variant_text(text, VARIANTS[v]))
                t0 = time.perf_counter()
                doc = run_replay(
                    path,
                    chain,
                    [a.real / f"{chain}_train.csv"],
                    [a.real / f"{chain}_validation.csv"],
                    a.seeds,
                    a.out / f"{chain}_{v}",
                    a.workers,
                )
            row = {
                "chain": chain,
                "variant": v,
                "seeds": a.seeds,
                "contacts": doc["contacts"],
                "rows": doc["rows"],
                "wall_s": time.perf_counter() - t0,
            }
            rows.append(row)
            (a.out / "attribution.json").write_text(json.dumps(rows, indent=1))
            print(
                json.dumps({k: row[k] for k in ("chain", "variant", "contacts", "wall_s")}),
                flush=True,
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
