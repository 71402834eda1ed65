"""The one reader of a campaign folder (`CampaignFolder`).

Everything that reads what a campaign left (the stages' typed results, the contacts and
validation holds, the pool, the identification's arrays, report.json) reads it here: the
campaign itself (resume), report.json, report.md and its figures, the recording, the study
rows and the scripts. The writer is `planecal.campaign.workdir.WorkDir` (atomic writes);
``tests/test_folder_reader.py`` checks that no other module opens the campaign's files.

Every record is sealed (`planecal.campaign.integrity`): an accessor that finds a record or file
that is not what was written raises `CorruptRecord`, naming it. In a folder with campaign.json
every record must carry its seal; older folders' records are read as they are.

Layout::

    DIR/campaign.json                what the folder is: scenario, seed, versions (`identity`)
    DIR/report.json                  what `report_json.build_report` made of the folder
    DIR/stages/<stage>.json          {"key", "seconds", "result"}: one finished stage
    DIR/contacts/<side>_<row>.json   one played contact (`ContactRecord`) and its .npz series
    DIR/validation/<side>_<row>.json one validation posture held by each model
    DIR/pool/pool.npz                the candidate pool
    DIR/identification.npz           the estimate, its covariance, the truth in its base
    DIR/figures/<side>_selection.npz the selection's curves (with the figures)
"""

from __future__ import annotations

import zipfile
import zlib
from functools import cached_property
from pathlib import Path
from typing import TypeVar

import numpy as np

from planecal.campaign.integrity import CorruptRecord, check_files, read_record
from planecal.campaign.results import (
    STAGES,
    ContactRecord,
    ExperimentResult,
    IdentificationResult,
    SelectionResult,
    TruthResult,
    ValidationRecord,
    ValidationResult,
)
from planecal.core.errors import PlanecalError

STAGES_DIR, CONTACTS_DIR, VALIDATION_DIR = "stages", "contacts", "validation"
T = TypeVar("T")

POOL_FILE = ("pool", "pool.npz")
IDENTIFICATION_FILE = "identification.npz"
REPORT_FILE = "report.json"
CAMPAIGN_FILE = "campaign.json"


def stage_files(stage: str, chains) -> list[str]:
    """The files a stage writes that the stage record vouches for (size and sha256): what
    later stages, the report and the recording read besides the records."""
    return {
        "truth": ["nominal.urdf", "truth.urdf"],
        "pool": ["/".join(POOL_FILE), "pool/pool_stats.json"],
        "selection": [f"figures/{s}_selection.{x}" for s in chains for x in ("npz", "json")],
        "identification": [IDENTIFICATION_FILE, "calibrated.urdf", "compliance.json"],
    }.get(stage, [])


def _stem(side: str, row: int) -> str:
    return f"{side}_{int(row):05d}"


def _load_npz(path: Path) -> dict[str, np.ndarray]:
    """The arrays of an npz file (a truncated or damaged one: `CorruptRecord`)."""
    try:
        with np.load(path, allow_pickle=False) as z:
            return dict(z)
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile, zlib.error) as e:
        if isinstance(e, OSError) and e.errno is not None:
            raise  # an error of the operating system (a refused permission): its own line
        raise CorruptRecord(path, f"not a readable npz file: {e}") from None


class CampaignFolder:
    """A campaign folder, read: every accessor returns None where its file is absent."""

    def __init__(self, root: str | Path):
        self.root = Path(root)

    def path(self, *parts: str) -> Path:
        """A path inside the folder (nothing created)."""
        return self.root.joinpath(*parts)

    def _read(self, *parts: str) -> dict | None:
        """A sealed record, checked (None: no file); strict where campaign.json is."""
        got = read_record(self.path(*parts), strict=self.path(CAMPAIGN_FILE).is_file())
        return None if got is None else got[0]

    def vouched(self, *parts: str) -> dict[str, dict]:
        """The files the record at ``parts`` vouches for: {relative path: size and sha256}."""
        got = read_record(self.path(*parts), strict=self.path(CAMPAIGN_FILE).is_file())
        return {} if got is None else got[1]

    def check_vouched(self, *parts: str) -> None:
        """Check that the files the record at ``parts`` vouches for are as written
        (`CorruptRecord` naming the first that is not)."""
        check_files(self.path(*parts), self.root, self.vouched(*parts))

    def identity(self) -> dict | None:
        """campaign.json: what the folder is (`planecal.campaign.identity`); None: none."""
        got = read_record(self.path(CAMPAIGN_FILE), strict=True)
        return None if got is None else got[0]

    def looks_like_campaign(self) -> bool:
        """Whether the folder holds what a campaign writes (stage records or report.json),
        with or without campaign.json."""
        return self.path(REPORT_FILE).is_file() or any(self.path(STAGES_DIR).glob("*.json"))

    def require(self, value: T | None, what: str) -> T:
        """``value``, or a one-line error saying that ``what`` is missing from the folder."""
        if value is None:
            raise PlanecalError(f"{self.root} has no {what}")
        return value

    # ---- stages ----------------------------------------------------------------------------

    def stage_record(self, stage: str) -> dict | None:
        """``stages/<stage>.json`` as written: {"key", "seconds", "result"}."""
        return self._read(STAGES_DIR, f"{stage}.json")

    def finished(self, stage: str, key: str | None = None) -> dict | None:
        """The record of a finished stage (computed from inputs ``key`` when given)."""
        rec = self.stage_record(stage)
        return rec if rec is not None and (key is None or rec.get("key") == key) else None

    def check_stage_files(self, stage: str) -> None:
        """Check the files the stage record vouches for (`CorruptRecord` if one differs)."""
        self.check_vouched(STAGES_DIR, f"{stage}.json")

    def stage(self, stage: str, key: str | None = None):
        """The typed result of a finished stage (`planecal.campaign.results.STAGES`)."""
        rec = self.finished(stage, key)
        return None if rec is None else STAGES[stage].from_json_dict(rec["result"])

    def timings(self) -> dict[str, float]:
        """Seconds each finished stage took, in the campaign's order."""
        return {s: rec["seconds"] for s in STAGES if (rec := self.stage_record(s)) is not None}

    @property
    def truth(self) -> TruthResult | None:
        """The truth stage's result (None: not finished)."""
        return self.stage("truth")

    @property
    def selection(self) -> SelectionResult | None:
        """The selection stage's result (None: not finished)."""
        return self.stage("selection")

    @property
    def experiment(self) -> ExperimentResult | None:
        """The experiment stage's result (None: not finished)."""
        return self.stage("experiment")

    @property
    def identification(self) -> IdentificationResult | None:
        """The identification stage's result (None: not finished)."""
        return self.stage("identification")

    @property
    def validation(self) -> ValidationResult | None:
        """The validation stage's result (None: not finished)."""
        return self.stage("validation")

    # ---- contacts and validation holds -----------------------------------------------------

    def contact(
        self, side: str, row: int, key: str | None = None, series: bool = False
    ) -> ContactRecord | None:
        """``contacts/<side>_<row>.json`` (made from inputs ``key`` when given); ``series``:
        its time series checked too (`CorruptRecord` when it is not the one written)."""
        rel = (CONTACTS_DIR, f"{_stem(side, row)}.json")
        d = self._read(*rel)
        if d is None or (key is not None and d.get("key") != key):
            return None
        if series:
            self.check_vouched(*rel)
        return ContactRecord.from_json_dict(d)

    def played_contacts(self) -> list[ContactRecord]:
        """Every contact the experiment stage played, in its order (those on disk)."""
        ex = self.experiment
        return [c for a in (ex.contacts if ex else []) if (c := self.contact(a.side, a.row))]

    def contact_series(self, side: str, row: int) -> dict[str, np.ndarray] | None:
        """A contact's time series (``contacts/<side>_<row>.npz``)."""
        p = self.path(CONTACTS_DIR, f"{_stem(side, row)}.npz")
        if not p.is_file():
            return None
        self.check_vouched(CONTACTS_DIR, f"{_stem(side, row)}.json")
        return _load_npz(p)

    def has_series(self, side: str, row: int) -> bool:
        """Whether contact ``side`` ``row`` has its time series (``contacts/<stem>.npz``)."""
        return self.path(CONTACTS_DIR, f"{_stem(side, row)}.npz").is_file()

    def held(self, side: str, row: int, key: str | None = None) -> ValidationRecord | None:
        """``validation/<side>_<row>.json`` (made from inputs ``key`` when given)."""
        d = self._read(VALIDATION_DIR, f"{_stem(side, row)}.json")
        if d is None or (key is not None and d.get("key") != key):
            return None
        return ValidationRecord.from_json_dict(d)

    def validation_records(self) -> list[ValidationRecord]:
        """Every validation posture on disk, by file name."""
        return [
            ValidationRecord.from_json_dict(d)
            for p in sorted(self.path(VALIDATION_DIR).glob("*.json"))
            if (d := self._read(VALIDATION_DIR, p.name)) is not None
        ]

    # ---- arrays ----------------------------------------------------------------------------

    @cached_property
    def pool(self):
        """The candidate pool (`planecal.calib.design.pool.Pool`), loaded once."""
        from planecal.calib.design.pool import load_pool

        return load_pool(self.path(*POOL_FILE))

    @cached_property
    def pool_postures(self):
        """The selection's view of the pool (`Pool.postures`)."""
        return self.pool.postures(self.path(*POOL_FILE))

    def identification_arrays(self) -> dict[str, np.ndarray] | None:
        """identification.npz: xb, xb_true, std, covariance, base_names, cost_history."""
        p = self.path(IDENTIFICATION_FILE)
        return _load_npz(p) if p.is_file() else None

    def selection_curves(self, side: str) -> dict[str, np.ndarray] | None:
        """The selection's curves of a chain (``figures/<side>_selection.npz``)."""
        p = self.path("figures", f"{side}_selection.npz")
        return _load_npz(p) if p.is_file() else None

    # ---- files beside ----------------------------------------------------------------------

    @property
    def report_path(self) -> Path:
        """Where report.json is (or will be)."""
        return self.path(REPORT_FILE)

    def report(self) -> dict | None:
        """report.json, as written (JSON types); `CorruptRecord` when it is not JSON."""
        got = read_record(self.path(REPORT_FILE))
        return None if got is None else got[0]

    def urdf(self, label: str) -> str | None:
        """``<label>.urdf``'s text (nominal, truth, calibrated)."""
        p = self.path(f"{label}.urdf")
        if not p.is_file():
            return None
        try:
            return p.read_bytes().decode("utf-8")
        except UnicodeDecodeError:
            raise CorruptRecord(p, "not UTF-8 text") from None
