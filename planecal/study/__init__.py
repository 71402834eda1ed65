"""Studies: many campaigns (or synthetic round trips) as one experiment, run on Ray.

A study file names a scenario, seeds and a grid of scenario overrides; every run is one Ray task,
on a local instance or on a cluster, and its row goes into results.csv / results.json as it
finishes. Ray is the optional extra ``planecal[cluster]``: nothing here imports it until a study
runs.
"""

from planecal.study.engine import CPUS_PER_RUN, MAX_RETRIES, run_study
from planecal.study.gather import gather_campaigns
from planecal.study.record import HEAVY_STATES, StudyWarning
from planecal.study.report import write_study_report
from planecal.study.roundtrip_run import RoundtripConfig, run_roundtrip
from planecal.study.rows import COLUMNS, STATUSES, row_from_report
from planecal.study.spec import KINDS, RunConfig, Study, load_study

__all__ = [
    "COLUMNS",
    "CPUS_PER_RUN",
    "HEAVY_STATES",
    "KINDS",
    "MAX_RETRIES",
    "STATUSES",
    "RoundtripConfig",
    "RunConfig",
    "Study",
    "StudyWarning",
    "gather_campaigns",
    "load_study",
    "row_from_report",
    "run_roundtrip",
    "run_study",
    "write_study_report",
]
