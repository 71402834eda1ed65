"""Study files and the `planecal study` command's input checks (no Ray run here: fast)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from planecal.cli import main
from planecal.core.errors import PlanecalError
from planecal.scenario import load_scenario, scenario_keys, with_overrides
from planecal.study import COLUMNS, load_study, row_from_report, write_study_report

ROOT = Path(__file__).parents[1]
STUDIES = sorted((ROOT / "studies").glob("*.toml"))


def _study(tmp_path: Path, body: str) -> Path:
    path = tmp_path / "s.toml"
    path.write_text(body)
    return path


GOOD = f'scenario = "{ROOT / "scenarios" / "quick.toml"}"\nseeds = [0, 1]\n'


def test_grid_expands_to_the_product_times_the_seeds(tmp_path):
    s = load_study(
        _study(
            tmp_path,
            GOOD + '[grid]\n"experiment.encoder_sigma_deg" = [0.01, 0.02]'
            '\n"selection.max_per_chain" = [30, 35, 40]\n',
        )
    )
    runs = s.runs()
    assert len(runs) == 2 * 3 * 2 and len({r.run_id for r in runs}) == len(runs)
    r = runs[-1]
    assert r.run_id == "encoder_sigma_deg=0.02__max_per_chain=40__seed=1"
    assert r.scenario.experiment.encoder_sigma_deg == 0.02
    assert r.scenario.selection.max_per_chain == 40
    assert r.scenario.candidates == load_scenario(ROOT / "scenarios" / "quick.toml").candidates
    assert runs[0].fingerprint() != runs[1].fingerprint()  # the seed is part of the run


@pytest.mark.parametrize(
    "body, message",
    [
        (GOOD + "colour = 1\n", "unknown key or table 'colour'; valid: name"),
        (
            GOOD + '[grid]\n"experiment.encoder_noise" = [0.1]\n',
            "unknown scenario key 'experiment.encoder_noise'; valid in [experiment]: "
            "encoder_sigma_deg",
        ),
        (GOOD + '[grid]\n"optics.x" = [0.1]\n', "a key is 'table.key' with a table among truth"),
        (
            GOOD + '[grid]\n"experiment.encoder_sigma_deg" = [0.01, -1]\n',
            "experiment.encoder_sigma_deg must be a number in [0.0, 5.0]; got -1",
        ),
        (GOOD + '[grid]\n"experiment.encoder_sigma_deg" = 0.01\n', "must be a non-empty list"),
        (GOOD + '[grid]\n"selection.k_rule" = ["global", "global"]\n', "repeats a value"),
        ('scenario = "nowhere.toml"\nseeds = [0]\n', "nowhere.toml does not exist"),
        (
            f'scenario = "{ROOT / "scenarios" / "quick.toml"}"\nseeds = [0, 0]\n',
            "seeds must be a non-empty list of distinct integers",
        ),
        ("seeds = [0]\n", 'scenario = "path/to/scenario.toml" is required'),
        ('kind = "batch"\nseeds = [0]\n', "kind must be one of campaign, roundtrip"),
        (
            'kind = "roundtrip"\nseeds = [0]\n[roundtrip]\ntrain = 0\n',
            "roundtrip.train must be an integer in [1, 100000]; got 0",
        ),
        (
            'kind = "roundtrip"\nseeds = [0]\n[grid]\n"experiment.encoder_sigma_deg" = [0.1]\n',
            "unknown roundtrip key 'experiment.encoder_sigma_deg'; valid: roundtrip.train",
        ),
        ('kind = "roundtrip"\nseeds = {first = 0, count = 0}\n', "seeds as a table must be"),
    ],
)
def test_a_bad_study_file_exits_2_with_one_line(tmp_path, capsys, body, message):
    """Through the CLI's main (in-process: each case is a parse, not a run)."""
    path = _study(tmp_path, body)
    assert main(["study", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists()


def test_without_ray_the_command_says_how_to_get_it(tmp_path):
    """Ray made unimportable in a fresh interpreter (as when the extra is not installed)."""
    path = _study(tmp_path, 'kind = "roundtrip"\nseeds = [0]\n')
    code = (
        "import sys; sys.modules['ray'] = None; from planecal.cli import main; "
        f"sys.exit(main(['study', {str(path)!r}, '--out', {str(tmp_path / 'out')!r}]))"
    )
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert p.returncode == 2
    assert "pip install -e '.[cluster]'" in p.stderr and "Traceback" not in p.stderr


def test_an_override_is_checked_like_the_scenario_file():
    sc = load_scenario(ROOT / "scenarios" / "quick.toml")
    assert with_overrides(sc, {"candidates.target_grid": [2, 2]}).candidates.target_grid == (2, 2)
    with pytest.raises(PlanecalError, match=r"target_lateral_m must be \[low, high\]"):
        with_overrides(sc, {"candidates.target_lateral_m": [0.3, 0.1]})
    assert set(scenario_keys()) >= {"experiment.encoder_sigma_deg", "recording.enabled"}


@pytest.mark.parametrize("path", STUDIES, ids=[p.stem for p in STUDIES])
def test_shipped_studies_are_valid(path):
    import tomllib

    grid = tomllib.loads(path.read_text()).get("grid", {})
    missing = [
        k for k in grid if "." in k and not k.startswith("roundtrip.") and k not in scenario_keys()
    ]
    if missing:  # selection.toml until the design issue's [selection] method lands
        pytest.skip(
            f"{path.name}: the scenario has no key {', '.join(missing)} yet "
            "(branch issue13); checked once it is merged"
        )
    s = load_study(path)
    assert s.runs() and s.name == path.stem


def test_shipped_study_sizes_are_the_issues():
    sizes = {p.stem: p for p in STUDIES}
    assert {"seeds", "noise", "selection"} <= set(sizes)
    seeds = load_study(sizes["seeds"])
    assert seeds.scenario.name == "default" and len(seeds.runs()) == 10
    noise = load_study(sizes["noise"])
    assert noise.grid == {"experiment.encoder_sigma_deg": (0.005, 0.01, 0.02, 0.05)}
    assert len(noise.seeds) == 5 and len(noise.runs()) == 20


def test_rows_and_report_from_run_reports(tmp_path):
    """Rows read the numbers report.json holds; report.md counts NEES inside the chi2 band."""
    study = load_study(_study(tmp_path, 'kind = "roundtrip"\nseeds = [0, 1, 2]\n'))
    rows = []
    for i, nees in enumerate([114.0, 300.0, 100.0]):
        rep = {
            "kind": "roundtrip",
            "seed": i,
            "settings": {"roundtrip": {}},
            "experiment": {"attempted": 82, "succeeded": 82},
            "selection": {"left": {"k": 41}, "right": {"k": 41}},
            "validation_z_mm": {"nominal": 19.0, "calibrated": 1.5},
            "recovery": {"nees": nees, "dof": 114},
            "timings_s": {"total": 3.0},
        }
        rows.append(row_from_report(f"seed={i}", rep, []))
    assert list(rows[0])[: len(COLUMNS)] == list(COLUMNS)
    assert rows[0]["k_left"] == 41 and rows[0]["validation_floor_z_mm"] is None
    md = write_study_report(tmp_path, study, rows).read_text()
    assert "2 of 3 runs (66.7 %) inside the chi2 95 % band" in md  # [86, 145] for 114 dof
    for fig in ("ratios", "nees", "success_time"):
        assert (tmp_path / "figures" / f"{fig}.png").stat().st_size > 1000
    assert json.loads(json.dumps(rows)) == rows


def test_a_run_scratch_folder_holding_another_campaign_is_emptied(tmp_path):
    """A study resumed after its scenario was edited: the run's scratch folder (named by the
    grid point) holds the old campaign, which the worker clears instead of failing the row."""
    from planecal.campaign.folder import CAMPAIGN_FILE
    from planecal.campaign.identity import identity
    from planecal.campaign.workdir import WorkDir
    from planecal.study.worker import _clear_stale_scratch

    sc = load_scenario("scenarios/quick.toml")
    same, other_seed, other_sc = (tmp_path / n for n in ("same", "seed", "scenario"))
    edited = with_overrides(sc, {"candidates.target_grid": [2, 2]})
    for work, (s, seed) in zip(
        (same, other_seed, other_sc), ((sc, 3), (sc, 4), (edited, 3)), strict=True
    ):
        WorkDir(work).write_record(CAMPAIGN_FILE, identity(s, seed))
        (work / "stages").mkdir(exist_ok=True)
        (work / "stages" / "truth.json").write_text("{}")
    for work in (same, other_seed, other_sc):
        _clear_stale_scratch(work, sc, 3)
    assert (same / "stages" / "truth.json").is_file()  # the same campaign: resumed as it is
    assert not other_seed.exists() and not other_sc.exists()
