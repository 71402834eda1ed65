"""``planecal replay`` from end to end: play every seed, calibrate everything, write the report."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from pathlib import Path

from planecal.core.errors import PlanecalError
from planecal.models import get_chain

Progress = Callable[[str, int], Callable[[str], None]]
"""progress(stage, total) -> tick(label)."""


def _silent(stage: str, total: int) -> Callable[[str], None]:
    return lambda label: None


def _prefixed(tick: Callable[[str], None], prefix: str) -> Callable[[str], None]:
    return lambda label: tick(f"{prefix} {label}")


def run_replay(
    scenario_path: Path,
    side: str,
    train: Sequence[Path],
    validate: Sequence[Path],
    seeds: Sequence[int],
    out: Path,
    workers: int = 1,
    resume: bool = False,
    progress: Progress | None = None,
    effort_scale: float | None = None,
) -> dict:
    """Replay the logs on every seed, calibrate them and the real logs with every method, and
    write ``out/fidelity.json``, ``out/report.md``, ``out/fidelity.png`` (and each seed's
    ``seed_<N>/`` folder: the replayed CSV files, contacts.json, contacts/, identify/).

    ``effort_scale``: None takes the scenario's ``[experiment] effort_scale``.

    Returns the fidelity document.
    """
    from planecal.replay.driver import replay_seed
    from planecal.replay.fidelity import (
        calibrate_all,
        fidelity_document,
        report_markdown,
        write_figure,
        write_json,
    )
    from planecal.replay.logs import read_logged
    from planecal.scenario import load_scenario, require_table_only

    t0 = time.perf_counter()
    side = get_chain(side).side
    if not validate:
        raise PlanecalError("--validate needs at least one held-out log")
    seeds = [int(s) for s in seeds]
    scenario = load_scenario(scenario_path)
    require_table_only(scenario, "a replay")
    if effort_scale is None:
        effort_scale = scenario.experiment.effort_scale
    if not (1.0 <= effort_scale <= 10.0):
        raise PlanecalError(f"--effort-scale must be in [1, 10]; got {effort_scale}")
    if len(set(seeds)) != len(seeds) or any(s < 0 for s in seeds):
        raise PlanecalError(f"--seeds must be distinct integers >= 0; got {seeds}")
    postures = read_logged(side, train, validate)
    if not any(p.role == "validation" for p in postures):
        raise PlanecalError(f"no {side}-chain posture in the --validate logs")
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise PlanecalError(f"--out {out} exists and is not a directory")
    out.mkdir(parents=True, exist_ok=True)
    progress = progress or _silent
    n_files = {"train": len(train), "validation": len(validate)}
    tick = progress("contacts", len(seeds) * len(postures))
    played = {}
    for s in seeds:
        played[s] = replay_seed(
            scenario,
            side,
            postures,
            s,
            out / f"seed_{s}",
            workers,
            resume,
            progress=_prefixed(tick, f"seed {s}"),
            n_files=n_files,
            effort_scale=effort_scale,
        )
    datasets = {"real": (list(train), list(validate))}
    for s, r in played.items():
        if not r.files.get("train") or not r.files.get("validation"):
            raise PlanecalError(
                f"seed {s}: no posture of a train or held-out log was recorded; "
                f"see {out / f'seed_{s}' / 'contacts.json'}"
            )
        datasets[f"seed_{s}"] = (r.files["train"], r.files["validation"])
    subset = played_everywhere(played, postures)
    if len(subset) < len(postures) and {p.role for p in subset} == {"train", "validation"}:
        datasets["real_played"] = write_logged_subset(out / "real_played", side, subset, n_files)
    from planecal.replay.fidelity import METHODS

    tick = progress("calibrations", len(datasets) * len(METHODS))
    results = calibrate_all(side, datasets, out, workers, progress=tick)
    contacts = [c for r in played.values() for c in r.contacts]
    doc = fidelity_document(
        side,
        seeds,
        {
            "attempted": len(contacts),
            "true_three_point": sum(1 for c in contacts if c["success"] and c["three_point"]),
        },
        results,
    )
    write_json(out / "fidelity.json", doc)
    write_figure(out / "fidelity.png", doc, results)
    meta = {
        "scenario": str(scenario_path),
        "effort_scale": effort_scale,
        "train": [str(p) for p in train],
        "validate": [str(p) for p in validate],
        "workers": workers,
        "wall_s": time.perf_counter() - t0,
    }
    from planecal.core.atomic import atomic_write_text

    atomic_write_text(
        out / "report.md",
        report_markdown(doc, results, {s: r.contacts for s, r in played.items()}, meta),
    )
    return doc


def played_everywhere(played: dict, postures) -> list:
    """The logged postures recorded in every seed's replay, in their order."""
    ok = [{c["pool_row"] for c in r.contacts if c["success"]} for r in played.values()]
    rows = set.intersection(*ok) if ok else set()
    return [p for i, p in enumerate(postures) if i in rows]


def write_logged_subset(
    folder: Path, side: str, postures, n_files: dict
) -> tuple[list[Path], list[Path]]:
    """The real logs restricted to ``postures`` (their logged angles, unchanged), in the real
    format: the same design as the replayed logs, for a like-for-like comparison."""
    from planecal.replay.logs import output_name, write_csv

    groups: dict[tuple[str, int], list] = {}
    for p in postures:
        groups.setdefault((p.role, p.file_index), []).append((p.label, p.joints))
    files: dict[str, list[Path]] = {"train": [], "validation": []}
    for (role, k), rows in sorted(groups.items()):
        files[role].append(
            write_csv(folder / output_name(side, role, k, n_files[role]), side, rows)
        )
    return files["train"], files["validation"]
