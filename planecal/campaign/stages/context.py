"""What every stage is a function of (`StageContext`), and the inputs' fingerprints."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from planecal.calib import NoiseModel
from planecal.campaign.folder import CampaignFolder
from planecal.campaign.workdir import WorkDir
from planecal.core.jsonio import input_hash
from planecal.models import Bench
from planecal.scenario import Scenario

Progress = Callable[[str, int | None], Callable[[str], None]]
"""progress(stage, total) -> tick(label): how the CLI shows bars; None: silent."""


def silent(stage: str, total: int | None) -> Callable[[str], None]:
    """The progress of no bar: every tick does nothing."""
    return lambda label: None


def scenario_dict(sc: Scenario) -> dict:
    """The scenario's tables as a plain dict (without its path: a moved file is the same run)."""
    d = dataclasses.asdict(sc)
    d.pop("path")
    return d


def stage_keys(sc: Scenario, seed: int) -> dict[str, str]:
    """Fingerprint of each stage's inputs: a stage (or a contact) is reused by ``--resume``
    only while everything it depends on is unchanged."""
    bench = _bench_key(sc)
    k = {
        "truth": input_hash("truth", sc.truth, seed),
        "pool": input_hash("pool", sc.candidates, bench),
        "identifiability": input_hash("identifiability", bench, seed),
    }
    k["contact"] = input_hash("contact", k["truth"], k["pool"], sc.experiment, bench, seed)
    noise_only = dataclasses.replace(sc.identification, model="geometric")  # the predicted
    k["selection"] = input_hash(
        "selection", k["pool"], sc.selection, sc.experiment, noise_only, seed
    )  # accuracy's noise, whatever the model
    k["experiment"] = input_hash("experiment", k["contact"], k["selection"])
    k["identification"] = input_hash("identification", k["experiment"], sc.identification)
    k["validation"] = input_hash("validation", k["identification"], sc.validation)
    return k


def _bench_key(sc: Scenario) -> dict:
    """The ``[bench]`` table as the stage keys hash it: without ``planes`` when there are none,
    so that a table-only scenario keeps the keys it had before planes existed."""
    d = dataclasses.asdict(sc.bench)
    if not d["planes"]:
        del d["planes"]
    return d


def contact_options():
    """How the contacts are played (and so how many encoder samples a record averages)."""
    from planecal import sim

    return sim.ContactConfig()


def noise_models(sc: Scenario, options=None) -> tuple[NoiseModel, NoiseModel]:
    """The identification's noise model of one recorded contact, and the encoder noise alone
    of a held posture (what the true model's validation error comes from)."""
    options = options or contact_options()
    noise = sc.identification.noise(sc.experiment, options.samples_averaged)
    return noise, NoiseModel(noise.encoder_sigma_rad, noise.encoder_resolution_rad)


@dataclass
class StageContext:
    """One campaign's inputs and folder, which each stage function reads (and the players,
    started once for the experiment and the validation)."""

    scenario: Scenario
    seed: int
    work: WorkDir
    """The writer of the folder."""
    folder: CampaignFolder
    """Its reader: the earlier stages' results, the contacts, the pool."""
    bench: Bench
    progress: Progress = silent
    workers: int = 1
    """Processes for the pool, the contacts and the validation holds (same numbers for any)."""
    keys: dict[str, str] = field(default_factory=dict)
    contact_options: Any = None
    _players: Any = field(default=None, repr=False)

    @classmethod
    def of(
        cls, scenario: Scenario, out, seed: int, workers: int, progress: Progress | None = None
    ) -> StageContext:
        """The context of a campaign of ``scenario`` with ``seed`` in folder ``out``."""
        work = WorkDir(out)
        return cls(
            scenario,
            seed,
            work,
            CampaignFolder(work.root),
            scenario.bench.bench(),
            progress or silent,
            workers,
            stage_keys(scenario, seed),
            contact_options(),
        )

    @property
    def sc(self) -> Scenario:
        """The scenario (short name)."""
        return self.scenario

    def noise_models(self) -> tuple[NoiseModel, NoiseModel]:
        """The identification's noise model and the truth floor's (`noise_models`)."""
        return noise_models(self.scenario, self.contact_options)

    def result(self, stage: str):
        """A finished stage's typed result, read back from its file."""
        return self.folder.require(
            self.folder.stage(stage, self.keys.get(stage)), f"finished {stage} stage"
        )

    def players(self):
        """The campaign's contact players on the true robot (``workers`` processes, started
        once for the experiment and the validation; `close` ends them)."""
        if self._players is None:
            from planecal.campaign.workers import PlayerConfig, Players

            spec = PlayerConfig.of(
                self.result("truth").errors,
                self.bench,
                self.scenario.experiment,
                self.folder.pool,
                self.contact_options,
                self.scenario.candidates.motion_limits(),
            )
            self._players = Players(spec, self.workers)
        return self._players

    def close(self) -> None:
        """End the worker processes, if any were started."""
        if self._players is not None:
            self._players.close()
            self._players = None
