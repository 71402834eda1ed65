"""One virtual calibration campaign, stage after stage, resumable (`Campaign`).

The stages are functions of a `StageContext` (`planecal.campaign.stages`, one module each).
Every stage writes its result into the campaign folder as it finishes (atomically), and
``resume=True`` reuses the finished stages and contacts whose inputs are unchanged; every later
stage reads a result back from its file (`planecal.campaign.folder.CampaignFolder`), whether it
was computed in this run or resumed.

The folder says what it is (``campaign.json``, `planecal.campaign.identity`): a new campaign
goes into a new or empty folder, ``resume`` continues only the campaign of the same scenario and
seed. A finished stage is reused only when its record, the files it vouches for and (the
experiment, the validation) the records of its contacts and postures are sound; what is not is
computed again with a `CorruptWarning` naming the file (a contact is played again, the other
records are reused).
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable
from pathlib import Path

from planecal.campaign.folder import CAMPAIGN_FILE, stage_files
from planecal.campaign.identity import check_folder, identity
from planecal.campaign.integrity import CorruptRecord, CorruptWarning
from planecal.campaign.results import STAGES
from planecal.campaign.stages import RUN, StageContext
from planecal.campaign.stages.context import Progress, scenario_dict, stage_keys
from planecal.campaign.stages.truth import sample_truth
from planecal.campaign.workers import check_workers
from planecal.core.errors import ScenarioError
from planecal.scenario import Scenario

__all__ = ["sample_truth", "scenario_dict", "stage_keys"]


class Campaign:
    """The stages of one campaign in ``out``; ``run()`` does them all.

    Args:
        scenario: the loaded scenario.
        out: campaign folder.
        seed: campaign seed (default: the scenario's).
        resume: reuse finished stages and contacts whose inputs are unchanged.
        progress: progress-bar factory (see `Progress`).
        workers: processes that build the candidate pool (when not cached) and play the
            contacts and validation holds (default: the machine's cores; 1: in this process).
            The results do not depend on it.
        note: called with one line as each stage starts, finishes or is reused (None: silent).

    Raises:
        PlanecalError: ``out`` is not new or empty (a new run), or holds no campaign, or the
            campaign of another scenario or seed (``resume``): nothing is written.
    """

    def __init__(
        self,
        scenario: Scenario,
        out: str | Path,
        seed: int | None = None,
        resume: bool = False,
        progress: Progress | None = None,
        workers: int | None = None,
        note: Callable[[str], None] | None = None,
    ):
        e = scenario.experiment
        if (
            e.effort_scale != 1.0
            or e.contact_force_n > 0
            or e.session_table_z_sigma_mm > 0
            or e.session_table_tilt_sigma_deg > 0
        ):
            raise ScenarioError(
                f"{scenario.path}: [experiment] effort_scale, contact_force_n and "
                "session_table_* are read by `planecal replay` only (a campaign plays the "
                "URDF's effort limits, the controller's own force and one session); set "
                "effort_scale = 1, contact_force_n = 0 and session_table_z_sigma_mm = "
                "session_table_tilt_sigma_deg = 0"
            )
        seed = scenario.seed if seed is None else int(seed)
        workers = check_workers(workers)
        self.identity = identity(scenario, seed)
        """What the folder's campaign.json says (`planecal.campaign.identity.identity`)."""
        new = check_folder(Path(out), self.identity, resume)  # before anything is written
        self.context = StageContext.of(scenario, out, seed, workers, progress)
        if new:
            self.context.work.write_record(CAMPAIGN_FILE, self.identity)
        self.note = note or (lambda line: None)
        self.this_run_s: float | None = None
        """Seconds the last `run` took (the stages it reused cost nothing)."""

    @property
    def folder(self):
        """The campaign folder's reader (`CampaignFolder`)."""
        return self.context.folder

    @property
    def seed(self) -> int:
        return self.context.seed

    @property
    def workers(self) -> int:
        return self.context.workers

    def stage(self, name: str):
        """The stage's typed result: read back when it is finished with the same inputs,
        else computed, written, then read back (both paths give the same result)."""
        key = self.context.keys[name]
        where = f"stage {list(STAGES).index(name) + 1}/{len(STAGES)} {name}"
        if self.reusable(name):
            self.note(f"{where}: finished earlier, reused")
        else:
            self.note(f"{where} ...")
            t0 = time.perf_counter()
            result = RUN[name](self.context)
            seconds = time.perf_counter() - t0
            self.context.work.finish(
                name,
                key,
                {"seconds": seconds, "result": result.to_json_dict()},
                stage_files(name, self.context.scenario.candidates.chains),
            )
            self.note(f"{where}: done in {seconds:.1f} s")
        return self.folder.stage(name, key)

    def reusable(self, name: str) -> bool:
        """Whether stage ``name`` finished from the same inputs and all it left is sound:
        its record, the files it vouches for, and the experiment's contacts (records and
        series) or the validation's postures. A corrupt record or file is named in a
        `CorruptWarning` (a contact's or a posture's when the stage replays it)."""
        keys = self.context.keys
        try:
            if self.folder.finished(name, keys[name]) is None:
                return False
            self.folder.check_stage_files(name)
        except CorruptRecord as e:
            warnings.warn(CorruptWarning(f"{e}: the {name} stage is computed again"), stacklevel=3)
            return False
        try:
            missing = self._missing_parts(name)
        except CorruptRecord:  # the stage names it as it plays or holds it again
            return False
        if missing:
            warnings.warn(
                CorruptWarning(
                    f"{self.folder.path(missing)} is missing or from other inputs: the {name} "
                    "stage is run again (what it holds is reused)"
                ),
                stacklevel=3,
            )
        return not missing

    def _missing_parts(self, name: str) -> str | None:
        """The first contact or posture record a finished stage needs that is absent (its
        path in the folder); `CorruptRecord` for one that is corrupt."""
        keys = self.context.keys
        if name == "experiment":
            for a in self.folder.stage(name).contacts:
                if self.folder.contact(a.side, a.row, keys["contact"], series=True) is None:
                    return f"contacts/{a.stem}.json"
        elif name == "validation":
            for p in self.folder.stage(name).touch.postures:
                if self.folder.held(p.side, p.row, keys["validation"]) is None:
                    return f"validation/{p.side}_{p.row:05d}.json"
        return None

    def run(self) -> dict[str, object]:
        """Every stage in order; stage name -> its typed result."""
        t0 = time.perf_counter()
        try:
            results = {name: self.stage(name) for name in STAGES}
        finally:
            self.context.close()
        self.this_run_s = time.perf_counter() - t0
        return results
