"""Study files (TOML): one scenario (or the synthetic round trip), seeds and a grid of overrides.

Validated as strictly as scenarios: an unknown key, an unknown scenario key in ``[grid]`` or a
bad value is a `ScenarioError` naming the file and the key. Every run's overridden scenario is
built here, on the driver, so that a bad combination stops the study before anything runs.
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal, get_args

from planecal.core.errors import PlanecalError, ScenarioError
from planecal.core.jsonio import input_hash
from planecal.core.settings import check_value, table_fields
from planecal.scenario import (
    Scenario,
    load_scenario,
    read_toml,
    require_table_only,
    with_overrides,
)
from planecal.study.roundtrip_run import RoundtripConfig

StudyKind = Literal["campaign", "roundtrip"]
"""A study runs whole campaigns, or synthetic round trips (no MuJoCo, thousands of draws)."""
KINDS: tuple[str, ...] = get_args(StudyKind)
"""campaign: each run is a whole MuJoCo campaign; roundtrip: the synthetic identification round
trip (no physics, a few seconds a run), for statistics that need thousands of draws."""
_TOP_LEVEL = ("name", "description", "kind", "scenario", "seeds", "grid", "roundtrip")
MAX_RUNS = 100_000


@dataclass(frozen=True)
class RunConfig:
    """One run of a study: its id (a folder name), seed, grid cell and what it runs."""

    run_id: str
    seed: int
    cell: int
    overrides: dict
    scenario: Scenario | None = None
    roundtrip: RoundtripConfig | None = None

    def fingerprint(self) -> str:
        """What the run computes; ``--resume`` reuses a finished run only while it matches."""
        from planecal.campaign.stages.context import scenario_dict

        what = scenario_dict(self.scenario) if self.scenario else self.roundtrip
        return input_hash("study-run", self.seed, what)

    def campaign_scenario(self) -> Scenario:
        """The scenario of a campaign run (a PlanecalError for a round trip)."""
        if self.scenario is None:
            raise PlanecalError(f"run {self.run_id} is a round trip, not a campaign")
        return self.scenario


@dataclass(frozen=True)
class Study:
    """A loaded study file."""

    path: Path
    name: str
    kind: StudyKind
    seeds: tuple[int, ...]
    description: str = ""
    scenario: Scenario | None = None
    roundtrip: RoundtripConfig | None = None
    grid: dict = field(default_factory=dict)
    """dotted key -> tuple of checked values; the runs are their product, times the seeds."""

    def campaign_scenario(self) -> Scenario:
        """The scenario that a campaign study's grid overrides (a PlanecalError otherwise)."""
        if self.scenario is None:
            raise PlanecalError(f"{self.path}: a {self.kind} study has no scenario")
        return self.scenario

    def roundtrip_config(self) -> RoundtripConfig:
        """The ``[roundtrip]`` that a roundtrip study's grid overrides (a PlanecalError
        otherwise)."""
        if self.roundtrip is None:
            raise PlanecalError(f"{self.path}: a {self.kind} study has no [roundtrip]")
        return self.roundtrip

    def cells(self) -> list[dict]:
        """The grid's cells: dotted key -> value, one dict per combination of values."""
        keys = list(self.grid)
        return [dict(zip(keys, values)) for values in itertools.product(*self.grid.values())]

    def runs(self) -> list[RunConfig]:
        """Every run, cell-major then seed, with a readable unique id."""
        out: list[RunConfig] = []
        seen: dict[str, dict] = {}
        for i, cell in enumerate(self.cells()):
            sc, rt = None, None
            if self.kind == "campaign":
                sc = with_overrides(self.campaign_scenario(), cell, f"{self.path}: [grid]")
                require_table_only(sc, "a study's campaign")
            else:
                rt = _roundtrip_with(self.roundtrip_config(), cell, f"{self.path}: [grid]")
            for seed in self.seeds:
                run_id = _run_id(cell, seed)
                if run_id in seen:
                    raise ScenarioError(
                        f"{self.path}: [grid] runs {seen[run_id]} and {cell} "
                        f"would share the folder name {run_id!r}"
                    )
                seen[run_id] = cell
                out.append(RunConfig(run_id, seed, i, cell, scenario=sc, roundtrip=rt))
        return out


def load_study(path: str | Path) -> Study:
    """Read and check a study file (see the module docstring)."""
    path = Path(path)
    data = read_toml(path, "study")
    for key in data:
        if key not in _TOP_LEVEL:
            raise ScenarioError(
                f"{path}: unknown key or table {key!r}; valid: " + ", ".join(_TOP_LEVEL)
            )
    for key in ("name", "description", "kind", "scenario"):
        if key in data and not isinstance(data[key], str):
            raise ScenarioError(f"{path}: {key} must be a string; got {data[key]!r}")
    kind = data.get("kind", "campaign")
    if kind not in KINDS:
        raise ScenarioError(f"{path}: kind must be one of {', '.join(KINDS)}; got {kind!r}")
    seeds = _seeds(path, data.get("seeds"))
    grid_table = data.get("grid", {})
    if not isinstance(grid_table, dict):
        raise ScenarioError(f'{path}: grid must be a table [grid] of "table.key" = [values]')
    scenario: Scenario | None = None
    roundtrip: RoundtripConfig | None = None
    if kind == "campaign":
        if "roundtrip" in data:
            raise ScenarioError(f'{path}: [roundtrip] is for kind = "roundtrip" only')
        if "scenario" not in data:
            raise ScenarioError(
                f'{path}: scenario = "path/to/scenario.toml" is required '
                "(relative to the study file)"
            )
        scenario = load_scenario(path.parent / data["scenario"])
    else:
        if "scenario" in data:
            raise ScenarioError(
                f"{path}: a roundtrip study has no scenario (set its sizes in [roundtrip])"
            )
        base = data.get("roundtrip", {})
        if not isinstance(base, dict):
            raise ScenarioError(f"{path}: roundtrip must be a table [roundtrip]")
        roundtrip = _roundtrip_with(
            RoundtripConfig(), {f"roundtrip.{k}": v for k, v in base.items()}, path
        )
    grid = {}
    for key, values in grid_table.items():
        if not isinstance(values, list) or not values:
            raise ScenarioError(
                f"{path}: [grid] {key!r} must be a non-empty list of values; got {values!r}"
            )
        for v in values:  # each value alone, so the message names the key and the value
            if scenario is not None:  # kind "campaign"
                with_overrides(scenario, {key: v}, f"{path}: [grid]")
            elif roundtrip is not None:
                _roundtrip_with(roundtrip, {key: v}, f"{path}: [grid]")
        if len({json.dumps(v) for v in values}) != len(values):
            raise ScenarioError(f"{path}: [grid] {key!r} repeats a value: {values!r}")
        grid[key] = tuple(values)
    study = Study(
        path=path,
        name=data.get("name", path.stem),
        kind=kind,
        seeds=seeds,
        description=data.get("description", ""),
        scenario=scenario,
        roundtrip=roundtrip,
        grid=grid,
    )
    n = len(seeds) * max(1, len(study.cells()))
    if n > MAX_RUNS:
        raise ScenarioError(f"{path}: {n} runs; at most {MAX_RUNS} in one study")
    study.runs()  # every cell's scenario is valid, and the run ids are unique
    return study


def _seeds(path: Path, value) -> tuple[int, ...]:
    """``seeds = [0, 1, 2]`` or ``seeds = {first = 0, count = 1000}``."""

    def ok_int(v):
        return isinstance(v, int) and not isinstance(v, bool) and 0 <= v < 2**32

    if isinstance(value, dict):
        if (
            set(value) != {"first", "count"}
            or not ok_int(value["first"])
            or not (ok_int(value["count"]) and 1 <= value["count"] <= MAX_RUNS)
        ):
            raise ScenarioError(
                f"{path}: seeds as a table must be {{first = N, count = M}} with "
                f"0 <= N < 2**32 and 1 <= M <= {MAX_RUNS}; got {value!r}"
            )
        return tuple(range(value["first"], value["first"] + value["count"]))
    if (
        not isinstance(value, list)
        or not value
        or not all(ok_int(v) for v in value)
        or len(set(value)) != len(value)
    ):
        raise ScenarioError(
            f"{path}: seeds must be a non-empty list of distinct integers in "
            f"[0, 2**32) or {{first = N, count = M}}; got {value!r}"
        )
    return tuple(value)


def _roundtrip_with(cfg: RoundtripConfig, overrides: dict, where) -> RoundtripConfig:
    spec = table_fields(RoundtripConfig)
    values = {}
    for dotted, v in overrides.items():
        table, _, key = str(dotted).partition(".")
        if table != "roundtrip" or key not in spec:
            raise ScenarioError(
                f"{where}: unknown roundtrip key {dotted!r}; valid: "
                + ", ".join(f"roundtrip.{k}" for k in spec)
            )
        values[key] = check_value(f"{where}: {dotted}", v, *spec[key])
    return dataclasses.replace(cfg, **values)


def _run_id(cell: dict, seed: int) -> str:
    """``encoder_sigma_deg=0.02__seed=3``: the last part of each grid key (the full key when
    two grid keys end alike), folder-safe."""
    short = [k.rsplit(".", 1)[-1] for k in cell]
    parts = [
        f"{s if short.count(s) == 1 else k}={_text(v)}"
        for s, k, v in zip(short, cell, cell.values())
    ]
    return "__".join([*parts, f"seed={seed}"])


def _text(v) -> str:
    text = json.dumps(v, separators=(",", ":")).strip('"')
    return re.sub(r"[^A-Za-z0-9._=+-]", "-", text)
