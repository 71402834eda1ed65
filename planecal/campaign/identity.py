"""What a campaign folder is (``campaign.json``), and whether a run may use a folder.

``campaign.json`` is written when a campaign starts in its folder: the scenario (name, file, the
sha256 of its tables and of each table), the seed, the planecal version and the folder's
format. A new run (no ``--resume``) goes into a new or empty folder only, so that it never
deletes what a folder holds; ``--resume`` continues only the campaign of the same scenario and
seed, in the folder it started in. Everything else stops with one line before anything is
written.
"""

from __future__ import annotations

import os
from pathlib import Path

from planecal.campaign.folder import CAMPAIGN_FILE, CampaignFolder
from planecal.campaign.integrity import CorruptRecord
from planecal.campaign.stages.context import scenario_dict
from planecal.core.errors import PlanecalError
from planecal.core.jsonio import input_hash
from planecal.scenario import Scenario

KIND = "planecal campaign"
"""``campaign.json``'s ``kind``."""
FOLDER_FORMAT = 1
"""Format of the campaign folder's layout (sealed records, campaign.json)."""
OUTPUT_ONLY = ("recording",)
"""Scenario tables that only say what is written after the stages (not part of its identity)."""


def identity(sc: Scenario, seed: int) -> dict:
    """``campaign.json`` of a campaign of ``sc`` with ``seed``."""
    from planecal import __version__

    d = scenario_dict(sc)
    tables = {k: v for k, v in d.items() if isinstance(v, dict) and k not in OUTPUT_ONLY}
    return {
        "kind": KIND,
        "format": FOLDER_FORMAT,
        "planecal": __version__,
        "scenario": sc.name,
        "scenario_file": str(Path(sc.path).resolve()),
        "scenario_sha256": input_hash(sc.name, tables, length=64),
        "tables": {k: input_hash(v) for k, v in sorted(tables.items())},
        "seed": int(seed),
    }


def _shown(names: list[str]) -> str:
    head = ", ".join(names[:3])
    return head + (f" and {len(names) - 3} more" if len(names) > 3 else "")


def check_folder(out: Path, want: dict, resume: bool) -> bool:
    """Check that a campaign ``want`` (`identity`) may run in ``out``; whether ``out`` is new
    or holds no file (so that ``campaign.json`` is to be written).

    Raises:
        PlanecalError: ``out`` holds something and this is a new run; or, with ``resume``, it
            holds no campaign, an older one without campaign.json, or the campaign of another
            scenario or seed (`CorruptRecord` for a corrupt campaign.json).
    """
    if out.exists() and not out.is_dir():
        raise PlanecalError(f"--out {out} exists and is not a directory")
    names = sorted(p.name for p in out.iterdir()) if out.is_dir() else []
    if not any(files for _, _, files in os.walk(out)):
        return True  # new, or empty folders only: nothing to lose, nothing to continue
    folder = CampaignFolder(out)
    try:
        held = folder.identity()
    except CorruptRecord as e:
        raise CorruptRecord(
            e.path,
            f"{e.reason}; it says which campaign {out} holds: put it back, or start the "
            "campaign again in a new folder",
        ) from None
    if held is not None and held.get("kind") != KIND:
        raise PlanecalError(f"--out {out}: its {CAMPAIGN_FILE} is not a campaign's")
    if not resume:
        what = (
            f"the campaign of scenario {held['scenario']!r}, seed {held['seed']}; pass --resume "
            "to continue it"
            if held
            else _shown(names)
        )
        raise PlanecalError(
            f"--out {out} is not empty (it holds {what}); a new campaign goes into a new or "
            "empty folder: choose another --out"
        )
    if held is None:
        if folder.looks_like_campaign():
            raise PlanecalError(
                f"--resume: {out} holds a campaign written before {CAMPAIGN_FILE} (an older "
                "planecal): which scenario and seed it ran cannot be checked; run it again "
                "into a new folder"
            )
        raise PlanecalError(
            f"--resume: {out} is not a campaign folder (no {CAMPAIGN_FILE}; it holds "
            f"{_shown(names)}); give the folder a campaign was started in, or a new one"
        )
    if held.get("format", 0) > FOLDER_FORMAT:
        raise PlanecalError(
            f"--resume: {out} is a campaign folder of format {held['format']} (planecal "
            f"{held.get('planecal')}); this planecal reads format {FOLDER_FORMAT}"
        )
    if held.get("seed") != want["seed"]:
        raise PlanecalError(
            f"--resume: {out} holds the campaign of seed {held.get('seed')}, not "
            f"{want['seed']} ({CAMPAIGN_FILE}); resume it with --seed {held.get('seed')}, or "
            f"choose another --out for seed {want['seed']}"
        )
    if held.get("scenario_sha256") != want["scenario_sha256"]:
        theirs, ours = held.get("tables", {}), want["tables"]
        differ = [f"[{t}]" for t in sorted(set(theirs) | set(ours)) if theirs.get(t) != ours.get(t)]
        what = (
            f"of scenario {held.get('scenario')!r}, not {want['scenario']!r}"
            if held.get("scenario") != want["scenario"]
            else f"of scenario {held.get('scenario')!r} with another "
            + (", ".join(differ) or "table")
        )
        raise PlanecalError(
            f"--resume: {out} holds the campaign {what} ({CAMPAIGN_FILE}; it ran "
            f"{held.get('scenario_file')}); resume it with the scenario it started with, or "
            "choose another --out"
        )
    return False


__all__ = ["FOLDER_FORMAT", "KIND", "OUTPUT_ONLY", "check_folder", "identity"]
