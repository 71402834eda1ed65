"""Scenario files (TOML): one strict loader for every stage's table.

Only what exists is accepted: an unknown table or key, a wrong type or an out-of-range value is a
`ScenarioError` naming the file, the key and the valid values. Absent keys take the defaults of
the table's dataclass; the valid ranges are declared on the dataclasses' fields
(`planecal.core.settings`).
"""

from __future__ import annotations

import dataclasses
import sys
from dataclasses import dataclass, field
from pathlib import Path

from planecal.config import (
    BenchConfig,
    ExperimentConfig,
    IdentificationConfig,
    RecordingConfig,
    SelectionConfig,
    TruthConfig,
    ValidationConfig,
)
from planecal.core.errors import PlanecalError, ScenarioError
from planecal.core.settings import check_value, table_fields
from planecal.sim.candidates.config import CandidatesConfig

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

_TABLES = {
    "truth": TruthConfig,
    "bench": BenchConfig,
    "candidates": CandidatesConfig,
    "selection": SelectionConfig,
    "experiment": ExperimentConfig,
    "identification": IdentificationConfig,
    "validation": ValidationConfig,
    "recording": RecordingConfig,
}
_TOP_LEVEL = {"name": str, "description": str, "seed": int}
SEED_LIMIT = 2**32
"""The scenario's ``seed`` is an integer in [0, 2**32), as the CLI's ``--seed``."""


@dataclass(frozen=True)
class Scenario:
    """A loaded scenario file: one attribute per table, plus name, description and seed.

    ``seed`` seeds the campaign (the injected errors, the encoders, the validation draw); the
    candidate pool has its own ``[candidates] seed`` so that pools are shared across campaigns.
    """

    path: Path
    name: str
    description: str = ""
    seed: int = 0
    truth: TruthConfig = field(default_factory=TruthConfig)
    bench: BenchConfig = field(default_factory=BenchConfig)
    candidates: CandidatesConfig = field(default_factory=CandidatesConfig)
    selection: SelectionConfig = field(default_factory=SelectionConfig)
    experiment: ExperimentConfig = field(default_factory=ExperimentConfig)
    identification: IdentificationConfig = field(default_factory=IdentificationConfig)
    validation: ValidationConfig = field(default_factory=ValidationConfig)
    recording: RecordingConfig = field(default_factory=RecordingConfig)


def read_toml(path: Path, what: str = "scenario") -> dict:
    """The TOML file's tables, or a PlanecalError: no such ``what`` file, or not valid TOML."""
    if path.is_dir():
        raise PlanecalError(f"{what} file {path} is a directory; expected a {what} .toml file")
    if not path.is_file():
        raise ScenarioError(f"{what} file {path} does not exist")
    try:
        return tomllib.loads(path.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise ScenarioError(f"{path}: not valid TOML: {e}") from None


def load_scenario(path: str | Path) -> Scenario:
    """Read a scenario TOML file (see the module docstring for the rules)."""
    path = Path(path)
    data = read_toml(path)
    values: dict = {}
    for key, value in data.items():
        if key in _TABLES:
            if not isinstance(value, dict):
                raise ScenarioError(f"{path}: {key} must be a table [{key}]")
            values[key] = _table(path, key, value)
        elif key in _TOP_LEVEL:
            kind = _TOP_LEVEL[key]
            if not isinstance(value, kind) or isinstance(value, bool):
                noun = "an integer" if kind is int else "a string"
                raise ScenarioError(f"{path}: {key} must be {noun}; got {value!r}")
            if key == "seed" and isinstance(value, int) and not 0 <= value < SEED_LIMIT:
                raise ScenarioError(f"{path}: seed must be an integer in [0, 2**32); got {value!r}")
            values[key] = value
        else:
            raise ScenarioError(
                f"{path}: unknown key or table {key!r}; valid: "
                + ", ".join([*_TOP_LEVEL, *(f"[{t}]" for t in _TABLES)])
            )
    values.setdefault("name", path.stem)
    return Scenario(path=path, **values)


def _table(path: Path, name: str, table: dict):
    cls = _TABLES[name]
    spec = table_fields(cls)
    values = {}
    for key, value in table.items():
        if key not in spec:
            raise ScenarioError(
                f"{path}: unknown key {key!r} in [{name}]; valid: " + ", ".join(spec)
            )
        values[key] = check_value(f"{path}: [{name}] {key}", value, *spec[key])
    try:
        return cls(**values)
    except PlanecalError as e:
        raise ScenarioError(f"{path}: [{name}]: {e}") from None


def require_table_only(sc: Scenario, what: str = "a campaign") -> None:
    """Refuse a scenario whose ``[bench]`` has further planes where only the table is built.

    Raises:
        ScenarioError: naming the planes and what reads them today.
    """
    if sc.bench.planes:
        names = ", ".join(p.name for p in sc.bench.planes)
        raise ScenarioError(
            f"{sc.path}: [bench] planes ({names}): {what} on planes beside the table is not "
            "built yet (the candidate pool and the contacts reach the boards, the selection, "
            "the identification and the validation the table only); `planecal "
            "identifiability --scenario` analyses them, `planecal candidates` draws them"
        )


def scenario_keys() -> dict[str, tuple]:
    """Every settable scenario key as ``"table.key"`` -> (type hint, field metadata)."""
    return {f"{t}.{k}": spec for t, cls in _TABLES.items() for k, spec in table_fields(cls).items()}


def with_overrides(sc: Scenario, overrides: dict, where: str = "override") -> Scenario:
    """``sc`` with dotted-key values replaced (``{"experiment.encoder_sigma_deg": 0.02}``),
    each checked as if it were written in the scenario file; errors name ``where``."""
    keys = scenario_keys()
    changed: dict[str, dict] = {}
    for dotted, value in overrides.items():
        table, _, key = str(dotted).partition(".")
        if table not in _TABLES:
            raise ScenarioError(
                f"{where}: unknown scenario key {dotted!r}; a key is "
                f"'table.key' with a table among {', '.join(_TABLES)}"
            )
        if dotted not in keys:
            raise ScenarioError(
                f"{where}: unknown scenario key {dotted!r}; valid in "
                f"[{table}]: {', '.join(table_fields(_TABLES[table]))}"
            )
        changed.setdefault(table, {})[key] = check_value(f"{where}: {dotted}", value, *keys[dotted])
    tables = {}
    for table, values in changed.items():
        try:
            tables[table] = dataclasses.replace(getattr(sc, table), **values)
        except PlanecalError as e:
            raise ScenarioError(f"{where}: [{table}]: {e}") from None
    return dataclasses.replace(sc, **tables)
