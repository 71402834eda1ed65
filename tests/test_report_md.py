"""report.md of the quick campaign: links, figures, and the numbers of report.json."""

from __future__ import annotations

import json
import re
import shutil
import struct
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from planecal.campaign.folder import CampaignFolder
from planecal.campaign.report.figures import FIGURES
from planecal.campaign.report.markdown import MISSING
from planecal.campaign.report.report_md import headline, write_report_md
from planecal.campaign.report.validation_sections import VALIDATION_ROWS, validation_section
from planecal.campaign.workdir import WorkDir

_IMAGE = re.compile(r"!\[[^\]]*\]\(([^)]+)\)")


def md_table(text: str, heading: str, first_header: str) -> list[dict[str, str]]:
    """The first table after ``heading`` whose first column is ``first_header``, as dicts."""
    lines = text[text.index(heading) :].splitlines()
    start = next(i for i, ln in enumerate(lines) if ln.startswith(f"| {first_header} |"))
    rows = []
    for ln in lines[start:]:
        if not ln.startswith("|"):
            break
        rows.append([c.strip() for c in ln.strip("|").split(" | ")])
    header, body = rows[0], rows[2:]
    return [dict(zip(header, r)) for r in body]


def same(cell: str, value) -> bool:
    """Whether a report cell states ``value`` (4 significant digits, MISSING for None)."""
    if value is None:
        return cell == MISSING
    return cell != MISSING and float(cell) == pytest.approx(value, rel=6e-4, abs=1e-12)


def png_size(path: Path) -> tuple[int, int]:
    """(width, height) from a PNG's IHDR chunk; fails on anything but a PNG."""
    head = path.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n", f"{path.name} is not a PNG"
    assert head[12:16] == b"IHDR"
    return struct.unpack(">II", head[16:24])


@pytest.fixture(scope="module")
def report(quick_campaign):
    return (
        json.loads((quick_campaign / "report.json").read_text()),
        (quick_campaign / "report.md").read_text(),
    )


def test_report_links_only_existing_relative_images(quick_campaign, report):
    """Every image link is relative, inside the folder, and points at a file; all figures are
    linked: the report's own and the selection ones."""
    links = _IMAGE.findall(report[1])
    for rel in links:
        assert not Path(rel).is_absolute() and ".." not in rel, rel
        assert (quick_campaign / rel).is_file(), f"report.md links a missing {rel}"
    wanted = {f"figures/{n}.png" for n in FIGURES} | {
        f"figures/{s}_{k}.png" for s in report[0]["selection"] for k in ("o1_vs_k", "weights")
    }
    assert wanted <= set(links)


def test_every_figure_is_a_png_of_sensible_size_with_its_data_beside(quick_campaign, report):
    """Each linked image is a PNG between 400 and 3000 px a side; the report's own figures
    have an npz beside them that loads without pickles."""
    for rel in _IMAGE.findall(report[1]):
        w, h = png_size(quick_campaign / rel)
        assert 400 <= w <= 3000 and 300 <= h <= 3000, (rel, w, h)
        assert (quick_campaign / rel).stat().st_size > 10_000, rel
    for name in FIGURES:
        with np.load(quick_campaign / "figures" / f"{name}.npz", allow_pickle=False) as z:
            assert z.files, name


def test_validation_table_states_the_numbers_of_report_json(report):
    """The validation table, parsed back, gives report.json's counts and mean errors."""
    rep, text = report
    rows = {r["model"]: r for r in md_table(text, "## Validation", "model")}
    for key, name in VALIDATION_ROWS:
        v, row = rep["validation"][key], rows[name]
        assert int(row["postures held [-]"]) == v["n"]
        assert int(row["failed [-]"]) == v["failed"]
        for k, h in (("z_mm", "z [mm]"), ("roll_deg", "roll [deg]"), ("pitch_deg", "pitch [deg]")):
            assert same(row[f"mean abs {h}"], v[k]), (name, k, row, v)


def test_prediction_table_states_the_numbers_of_report_json(report):
    """The prediction-error table, parsed back, gives report.json's counts and mean errors."""
    rep, text = report
    pred = rep["validation"]["prediction"]
    rows = {r["model"]: r for r in md_table(text, "Prediction error at the held", "model")}
    for key, name in VALIDATION_ROWS:
        assert int(rows[name]["postures [-]"]) == pred[key]["n"]
        for k, h in (("z_mm", "z [mm]"), ("roll_deg", "roll [deg]"), ("pitch_deg", "pitch [deg]")):
            assert same(rows[name][f"mean abs {h}"], pred[key][k]), (name, k)


def test_paired_validation_table_recomputes_from_the_posture_files(quick_campaign, report):
    """Where the models held different postures, the paired table gives, per model, the mean
    errors over the postures all three held, as the per-posture files on disk say."""
    rep, text = report
    held = {rep["validation"][k]["n"] for k, _ in VALIDATION_ROWS}
    records = [
        json.loads(p.read_text()) for p in sorted((quick_campaign / "validation").glob("*.json"))
    ]
    both = [r for r in records if all(r[m]["ok"] for m in ("nominal", "calibrated", "truth"))]
    if len(held) == 1 or not both:
        assert "that all three models held" not in text
        return
    rows = {r["model"]: r for r in md_table(text, "that all three", "model")}
    for (_, name), label in zip(VALIDATION_ROWS, ("nominal", "calibrated", "truth")):
        want = np.mean([np.abs(r[label]["z_roll_pitch_error"]) for r in both], axis=0)
        assert int(rows[name]["postures [-]"]) == len(both)
        for value, h in zip(want, ("z [mm]", "roll [deg]", "pitch [deg]")):
            assert same(rows[name][f"mean abs {h}"], value), (name, h)


def test_identification_table_states_the_residual_rms(report):
    """The "all" rows of the identification table are report.json's RMS before and after."""
    rep, text = report
    rows = md_table(text, "## Identification", "chain")
    ident = rep["identification"]
    for row in rows:
        if row["chain"] == "**all**":
            when = "before" if row["model"] == "nominal" else "after"
            for k, h in (
                ("z_mm", "z [mm]"),
                ("roll_deg", "roll [deg]"),
                ("pitch_deg", "pitch [deg]"),
            ):
                assert same(row[h], ident[when][k])
    assert sum(r["chain"] == "**all**" for r in rows) == 2


def test_recovery_table_sets_nees_against_its_chi2_band(report):
    """NEES and dof are report.json's; the band is the chi2 2.5 %..97.5 % interval."""
    rep, text = report
    (row,) = md_table(text, "## Parameter recovery", "NEES [-]")
    rec = rep["recovery"]
    assert same(row["NEES [-]"], rec["nees"]) and int(row["dof [-]"]) == rec["dof"]
    lo, hi = (float(x) for x in row["chi2 95 % band [-]"].split(" to "))
    assert lo == pytest.approx(stats.chi2.ppf(0.025, rec["dof"]), rel=6e-4)
    assert hi == pytest.approx(stats.chi2.ppf(0.975, rec["dof"]), rel=6e-4)
    assert row["inside the band"] == ("yes" if lo <= rec["nees"] <= hi else "no")


def test_recomputed_residuals_reproduce_the_identification_statistics(quick_campaign, report):
    """The per-contact residuals plotted (recomputed from the encoders with the identified
    errors) have the RMS the identification reported, per chain, before and after."""
    per_chain = report[0]["identification"]["per_chain"]
    with np.load(quick_campaign / "figures" / "residuals.npz") as z:
        for side, d in per_chain.items():
            for when in ("before", "after"):
                rms = np.sqrt(np.mean(z[f"{side}_{when}"] ** 2, axis=0))
                want = [d[when]["rms"][k] for k in ("z_mm", "roll_deg", "pitch_deg")]
                np.testing.assert_allclose(rms, want, rtol=1e-6)


def test_report_of_a_partial_campaign_says_what_is_missing(quick_campaign, tmp_path):
    """No DETMAX, no identification.npz, no contact time series, no rejected contact and no
    calibrated hold that succeeded: the report still gets written, says so, and drops the
    stale figures."""
    folder = tmp_path / "partial"
    shutil.copytree(
        quick_campaign,
        folder,
        ignore=lambda d, names: [
            n
            for n in names
            if n in ("pool", "recording.rrd") or (Path(d).name == "contacts" and n.endswith(".npz"))
        ],
    )
    (folder / "identification.npz").unlink()
    rep = json.loads((folder / "report.json").read_text())
    for s in rep["selection"].values():
        s.pop("detmax", None)
    rep["identification"]["rejected"] = []
    rep["validation"]["calibrated"] = {
        "z_mm": None,
        "roll_deg": None,
        "pitch_deg": None,
        "n": 0,
        "failed": 6,
        "rms": None,
    }
    (folder / "report.json").write_text(json.dumps(rep))
    stage = CampaignFolder(folder).stage_record("validation")
    for p in stage["result"]["touch"]["postures"]:
        p["calibrated"] = {"ok": False, "reason": "unreachable", "detail": "test"}
    WorkDir(folder).finish("validation", stage.pop("key"), stage)  # sealed, as a stage writes
    text = write_report_md(folder).read_text()
    assert "No validation posture succeeded with the calibrated model" in text
    assert "DETMAX did not run" in text and "No contact was rejected" in text
    for stale in ("parameters", "parameter_errors", "lm_cost", "contact_series"):
        assert not (folder / "figures" / f"{stale}.png").exists(), stale
    assert "identified vs true base parameters: not drawn" in text
    for rel in _IMAGE.findall(text):
        assert (folder / rel).is_file(), rel
    rows = {r["model"]: r for r in md_table(text, "## Validation", "model")}
    assert rows["calibrated"]["mean abs z [mm]"] == MISSING


def test_sections_without_their_stage_say_it_did_not_run(tmp_path):
    """A report.json without validation or recovery gives sentences, not errors."""
    assert validation_section(tmp_path, {})[-2] == "The validation stage did not run."
    text = "\n".join(headline({}))
    assert "the validation stage did not run" in text and "not computed" in text
