"""The fast kind of study run: `planecal roundtrip` (synthetic exact contacts, no MuJoCo).

A run takes seconds instead of minutes, so distributions that need thousands of draws (NEES
coverage, estimator bias) are affordable. Its report.json has the same row keys as a campaign's
where they mean the same; ``validation_*_z_mm`` are then the held-out RMS of z, and there is no
true-model floor (the contacts are exact).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from planecal.calib.model.noise import Weighting
from planecal.core.settings import subset_of, within
from planecal.models import CHAIN_NAMES


@dataclass(frozen=True)
class RoundtripConfig:
    """``[roundtrip]`` of a study file, with the CLI's defaults (`planecal roundtrip`)."""

    train: int = field(default=41, metadata=within(1, 100000))
    validation: int = field(default=9, metadata=within(1, 100000))
    noise_deg: float = field(default=0.05, metadata=within(0.0, 5.0))
    weighting: Weighting = "gls"
    chains: tuple[str, ...] = field(default=CHAIN_NAMES, metadata=subset_of(CHAIN_NAMES))


def run_roundtrip(cfg: RoundtripConfig, seed: int, out: Path | None = None) -> dict:
    """One round trip; its report (what report.json holds), with the keys rows read.

    With ``out``, also writes the run's heavy files there: truth.urdf (the sampled true robot)
    and calibrated.urdf (the identified one), each with its <side>_contact links, as
    `planecal roundtrip --out` does (the nominal URDF is the same for every run: left out).
    """
    from dataclasses import asdict

    from planecal.calib.estimation.roundtrip import round_trip
    from planecal.calib.model.noise import NoiseModel

    t0 = time.perf_counter()
    rt = round_trip(
        seed=seed,
        n_train=cfg.train,
        n_validation=cfg.validation,
        noise=NoiseModel(encoder_sigma_rad=float(np.deg2rad(cfg.noise_deg))),
        chains=cfg.chains,
        weighting=cfg.weighting,
    )
    d = rt.to_json_dict()
    if out is not None:
        from planecal.models import Bench
        from planecal.models.urdf import write_urdf

        contact = {s: Bench().contact_in_tool(s) for s in cfg.chains}
        write_urdf(Path(out) / "truth.urdf", rt.truth, contact, robot_name="talos_truth")
        write_urdf(
            Path(out) / "calibrated.urdf",
            rt.result.errors,
            contact,
            robot_name="talos_calibrated",
        )
    seconds = time.perf_counter() - t0
    n = cfg.train * len(cfg.chains)
    return {
        "kind": "roundtrip",
        "seed": seed,
        "settings": {"roundtrip": asdict(cfg)},
        **d,
        "experiment": {"attempted": n, "succeeded": n},
        "selection": {s: {"k": cfg.train} for s in cfg.chains},
        "validation_z_mm": {
            "nominal": d["validation"]["before"]["rms"]["z_mm"],
            "calibrated": d["validation"]["after"]["rms"]["z_mm"],
        },
        "timings_s": {"total": seconds},
    }
