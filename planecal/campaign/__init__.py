"""The end-to-end virtual calibration campaign (`run_campaign`)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from planecal.campaign.folder import CampaignFolder
from planecal.campaign.run import Campaign, Progress
from planecal.scenario import Scenario, require_table_only


def run_campaign(
    scenario: Scenario,
    out: str | Path,
    seed: int | None = None,
    resume: bool = False,
    progress: Progress | None = None,
    workers: int | None = None,
    note: Callable[[str], None] | None = None,
) -> dict:
    """Run (or resume) a campaign in ``out``, then write report.md with its figures and (if
    the scenario's ``[recording]`` is enabled) recording.rrd; returns report.json's content.
    ``workers``: processes for the contacts and validation holds (default: the machine's
    cores); the numbers do not depend on it. ``note``: called with a line per stage (`Campaign`).
    report.json is written only once every stage's records are sound (`Campaign.reusable`)."""
    from planecal.campaign.recording.writer import write_recording
    from planecal.campaign.report.report_json import build_report
    from planecal.campaign.report.report_md import write_report_md
    from planecal.campaign.workdir import WorkDir

    require_table_only(scenario)
    c = Campaign(scenario, out, seed, resume, progress, workers, note)
    c.run()
    rep = build_report(c.folder, scenario, c.seed, workers=c.workers, this_run_s=c.this_run_s)
    WorkDir(out).write_json("report.json", rep)
    write_report_md(out)
    if scenario.recording.enabled:
        write_recording(out, scenario.recording.candidates_logged)
    return rep


__all__ = ["Campaign", "CampaignFolder", "Progress", "run_campaign"]
