"""One virtual calibration campaign, stage after stage, resumable.

truth -> candidate pool (cached) -> identifiability -> IROC selection per chain -> contacts in
MuJoCo -> joint identification (torso shared) -> recovery against the truth -> validation ->
report. Every stage writes its result into the campaign folder as it finishes (atomically), and
``resume=True`` reuses the finished stages and contacts whose inputs are unchanged.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from planecal.calib import (
    BootstrapNees,
    ErrorSigmas,
    GeometricErrors,
    IdentificationProblem,
    NoiseModel,
    analyse,
    bootstrap_nees,
    build_model,
    write_urdf,
)
from planecal.calib.estimation.roundtrip import truth_in_base
from planecal.calib.model.elastic import build_elastic_model, stiffness_summary, write_compliance
from planecal.campaign.experiment import largest_gain, next_ranked, play_planned, summarise
from planecal.campaign.identification_stage import (
    LM,
    compliance_test,
    identify_contacts,
    postures_of,
    with_ankle_wrench,
)
from planecal.campaign.selection_stage import select_chain
from planecal.campaign.stages import (
    STAGES,
    BaseCount,
    ChainSelection,
    ContactAttempt,
    ExperimentResult,
    IdentifiabilityResult,
    IdentificationResult,
    PoolResult,
    SelectionResult,
    TruthResult,
    ValidationResult,
)
from planecal.campaign.validation import (
    MAX_ATTEMPTS_FACTOR,
    pose6d_validation,
    touch_validation,
    unseen_rows,
)
from planecal.campaign.workdir import WorkDir, fingerprint
from planecal.campaign.workers import Players, RobotSpec, check_workers
from planecal.models import CHAIN_NAMES
from planecal.scenario import Scenario

COVARIANCE_CHECK_DRAWS = 6
"""Redraws of the identification's covariance check (`Campaign.covariance_check`): about 1.5 s
each for 54 contacts on the dev machine; enough to tell a design whose linearised covariance
fails (median NEES 4-56 x dof on random designs) from a consistent one (0.94-1.06 x dof)."""

Progress = Callable[[str, int | None], Callable[[str], None]]
"""progress(stage, total) -> tick(label): how the CLI shows bars; None: silent."""


def scenario_dict(sc: Scenario) -> dict:
    d = dataclasses.asdict(sc)
    d.pop("path")
    return d


def stage_keys(sc: Scenario, seed: int) -> dict[str, str]:
    """Fingerprint of each stage's inputs: a stage (or a contact) is reused by ``--resume``
    only while everything it depends on is unchanged."""
    k = {"truth": fingerprint("truth", sc.truth, seed),
         "pool": fingerprint("pool", sc.candidates, sc.bench),
         "identifiability": fingerprint("identifiability", sc.bench, seed)}
    k["contact"] = fingerprint("contact", k["truth"], k["pool"], sc.experiment, sc.bench, seed)
    noise_only = dataclasses.replace(sc.identification, model="geometric")  # the predicted
    k["selection"] = fingerprint("selection", k["pool"], sc.selection, sc.experiment,
                                 noise_only, seed)  # accuracy's noise, whatever the model
    k["experiment"] = fingerprint("experiment", k["contact"], k["selection"])
    k["identification"] = fingerprint("identification", k["experiment"], sc.identification)
    k["validation"] = fingerprint("validation", k["identification"], sc.validation)
    return k


def sample_truth(sc: Scenario, seed: int) -> GeometricErrors:
    """The injected errors of a campaign (all zero when ``[truth] scale = 0``)."""
    if sc.truth.scale == 0:
        return GeometricErrors.zero()
    rng = np.random.default_rng(np.random.SeedSequence([seed, 1]))
    return GeometricErrors.sample(rng, sc.truth.error_sigmas(), CHAIN_NAMES, shared_table=True)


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
    """

    def __init__(self, scenario: Scenario, out: str | Path, seed: int | None = None,
                 resume: bool = False, progress: Progress | None = None,
                 workers: int | None = None):
        self.workers = check_workers(workers)
        self.sc = scenario
        self.seed = scenario.seed if seed is None else int(seed)
        self.work = WorkDir(out)
        if not resume:
            self.work.clear_stages()
            for sub in ("contacts", "validation"):
                for p in (self.work.root / sub).glob("*"):
                    p.unlink()
        self.progress = progress or (lambda stage, total: (lambda label: None))
        self.bench = scenario.bench.bench()
        self.keys = stage_keys(scenario, self.seed)
        self.timings: dict[str, float] = {}
        self.results: dict[str, object] = {}
        """Stage name -> its typed result (`planecal.campaign.stages`), as ``run`` makes them."""
        from planecal import sim

        self.contact_options = sim.ContactOptions()
        """How the contacts are played (and so how many encoder samples a record averages)."""
        self._players: Players | None = None

    # ---- stages --------------------------------------------------------------------------

    def _stage(self, name: str, fn):
        """The stage's typed result: computed by ``fn`` and written, or read back when resumed
        (always through its JSON, so both paths give the same result)."""
        key = self.keys[name]
        rec = self.work.finished(name, key)
        if rec is None:
            t0 = time.perf_counter()
            result = fn()
            seconds = time.perf_counter() - t0
            self.work.finish(name, key, {"seconds": seconds, "result": result.to_json_dict()})
            rec = self.work.finished(name, key)
        self.timings[name] = rec["seconds"]
        return STAGES[name].from_json_dict(rec["result"])

    def truth_stage(self) -> TruthResult:
        truth = sample_truth(self.sc, self.seed)
        contact = {s: self.bench.contact_in_tool(s) for s in CHAIN_NAMES}
        write_urdf(self.work.path("nominal.urdf"), None, contact, robot_name="talos_nominal")
        write_urdf(self.work.path("truth.urdf"), truth, contact, robot_name="talos_truth")
        return TruthResult(truth)

    def pool_stage(self) -> PoolResult:
        from planecal.sim.candidates import build_pool

        tick = self.progress("candidates", None)
        _, stats = build_pool(self.sc.candidates, self.work.path("pool"), self.bench,
                              workers=self.workers, progress=False)  # the same for any N
        tick(f"{stats.get('in_pool')} candidates ({stats.get('cache')})")
        return PoolResult(int(stats["in_pool"]),
                          {k: stats[k] for k in ("requested", "attempts", "acceptance_rate",
                                                 "seconds", "cache", "rejected") if k in stats})

    def identifiability_stage(self) -> IdentifiabilityResult:
        out = {}
        full = build_model(self.bench)
        for label, sides in [(s, (s,)) for s in CHAIN_NAMES] + [("combined", CHAIN_NAMES)]:
            m = build_model(self.bench, sides, full.chains[sides[0]].model)
            b = analyse(m, seed=self.seed)
            out[label] = BaseCount(m.space.size, b.n_base,
                                   analyse(m, seed=self.seed, joints_only=True).n_base)
        return IdentifiabilityResult(out)

    def selection_stage(self) -> SelectionResult:
        from planecal.calib.design.pool import load_pool
        from planecal.plots.selection import write_selection_figures

        path = self.work.path("pool", "pool.npz")
        postures = load_pool(path).postures(path)
        out = {}
        for side in self.sc.candidates.chains:
            tick = self.progress(f"selection {side}", None)
            sel, rows, summary = select_chain(postures, side, self.sc.selection, self.seed,
                                              *self.noise_models())
            write_selection_figures(sel, self.work.root / "figures")
            out[side] = ChainSelection.from_json_dict(summary)
            tick(f"k = {summary['k']}")
        return SelectionResult(out)

    def experiment_stage(self, selection: SelectionResult) -> ExperimentResult:
        planned = {s: c.pool_rows for s, c in selection.chains.items()}
        wanted = {s: c.k for s, c in selection.chains.items()}
        players = self.players()
        tick = self.progress("contacts", sum(wanted.values()))
        contacts = play_planned(players, planned, wanted, self.choosers(selection),
                                self.work, self.seed, self.keys["contact"], progress=tick)
        return ExperimentResult(summarise(contacts),
                                [ContactAttempt(c["side"], int(c["row"]), bool(c["success"]),
                                                c["reason"]) for c in contacts])

    def identification_stage(self) -> IdentificationResult:
        contacts = [self.work.read_json(f"contacts/{c.stem}.json")
                    for c in self.results["experiment"].contacts]
        elastic = self.sc.identification.model == "elastic"
        model, base, res, used, rejected, estimator = self.identify(contacts, elastic)
        flex_model, flex, test = model, res, None  # the elastic fit, kept or not
        if elastic:
            test = compliance_test(res, self.sc.identification.compliance_test_alpha)
            if not test["kept"]:  # the data cannot tell the flexibility from zero
                model, base, res, used, rejected, estimator = self.identify(contacts, False)
        contact = {s: self.bench.contact_in_tool(s) for s in CHAIN_NAMES}
        write_urdf(self.work.path("calibrated.urdf"), res.errors, contact,
                   robot_name="talos_calibrated")
        truth = self.truth()
        true_c = self.true_compliance(model)
        near = None  # an elastic base represents the truth best where the data are
        if res.compliance:
            near = {s: np.array([c["q_encoders"] for c in used if c["side"] == s])
                    for s in model.space.chains}
        xb_true = truth_in_base(model, base, truth, seed=self.seed + 12345, extra=true_c,
                                near=near)
        err = res.xb - xb_true
        self.work.write_npz("identification.npz", {
            "xb": res.xb, "xb_true": xb_true, "std": res.std, "covariance": res.covariance,
            "base_names": np.array(res.base.names), "cost_history": np.array(res.cost_history)})
        noise = self.noise_models()[0]
        checkable = (not res.compliance and estimator == LM and noise.is_known
                     and noise.encoder_sigma_rad > 0)
        result = {**res.to_json_dict(), "estimator": estimator,
                  "model": "elastic" if res.compliance else "geometric",
                  "covariance_check": (self.covariance_check(model, base, res.xb, used)
                                       .to_json_dict() if checkable else None)}
        self.work.path("compliance.json").unlink(missing_ok=True)
        if elastic:
            std = dict(zip(flex.base.names, flex.std))  # how far its compliances are from 0
            true_flex = self.true_compliance(flex_model)
            if res.compliance:
                write_compliance(self.work.path("compliance.json"), model, res.compliance, std)
            result["compliance_test"] = test
            result["compliance"] = {
                n.rsplit(".", 1)[0]: stiffness_summary(
                    v, std[n], 1.0 / true_flex[n] if true_flex[n] > 0 else None)
                for n, v in flex.compliance.items()}
        return IdentificationResult(
            result=result,
            used=[(c["side"], c["row"]) for c in used],
            rejected=[{"side": c["side"], "row": c["row"], "d2": c["d2"],
                       "d2_threshold": c["d2_threshold"],
                       "truly_three_point": (c.get("truth") or {}).get("three_point")}
                      for c in rejected],
            recovery={"nees": res.nees(xb_true), "dof": res.base.n_base,
                      "max_abs_error_over_std": float(np.max(np.abs(err) / res.std)),
                      "rms_error_over_std": float(np.sqrt(np.mean((err / res.std) ** 2)))})

    def covariance_check(self, model, base, xb: np.ndarray, used: list[dict],
                         draws: int = COVARIANCE_CHECK_DRAWS, seed: int | None = None
                         ) -> BootstrapNees:
        """`planecal.calib.bootstrap_nees` of the estimate ``xb`` of a geometric ``model`` fitted
        to the contacts ``used`` (what a real campaign can tell of its covariance without the
        truth); the identification stage runs it on an LM estimate with a known encoder noise."""
        problem = IdentificationProblem(model, base,
                                        model.check_postures(postures_of(model, used)),
                                        self.noise_models()[0], self.sc.identification.weighting)
        return bootstrap_nees(problem, xb, draws=draws,
                              seed=self.seed if seed is None else seed)

    def model_and_base(self, elastic: bool) -> tuple:
        """The chain model (geometric or elastic) the identification fits, and its base
        parameters (remapped as ``[identification] remap`` says)."""
        model = build_elastic_model(self.bench) if elastic else build_model(self.bench)
        base = analyse(model, seed=self.seed)
        if self.sc.identification.remap == "prior":
            sigma = ErrorSigmas()  # the calibration's prior belief, not the injected truth's
            base = base.with_prior_remap(np.array([sigma.sigma(n) for n in model.space.names]))
        return model, base

    def identify(self, contacts: list[dict], elastic: bool) -> tuple:
        """The chain model (geometric or elastic), its base parameters, and
        `identify_contacts`'s result, used and rejected contacts and estimator."""
        model, base = self.model_and_base(elastic)
        if elastic:
            contacts = [with_ankle_wrench(c) for c in contacts]
        noise = self.noise_models()[0]
        return (model, base, *identify_contacts(model, base, contacts, noise,
                                                self.sc.identification.weighting))

    def true_compliance(self, model) -> dict[str, float]:
        """Each compliance parameter of ``model`` -> the scene's [rad/(N m)]: 1 / k on the
        injected hip-flex axes, 0 elsewhere (rigid)."""
        k = self.sc.experiment.hip_flex_stiffness_nm_per_rad
        from planecal.sim.options import SceneOptions

        axes = SceneOptions().hip_flex_axes if k > 0 else ()  # the scene's: both, x and y
        return {n: (1.0 / k if n.rsplit(".", 1)[0].rsplit("_", 1)[-1] in axes else 0.0)
                for cm in model.chains.values() for n in getattr(cm, "compliance_names", ())}

    def validation_stage(self) -> ValidationResult:
        from planecal.calib.design.pool import load_pool

        pool = load_pool(self.work.path("pool", "pool.npz"))
        rows = unseen_rows(pool, self.results["experiment"].played(), self.seed)
        models = self.belief_models()
        players = self.players()
        n = self.sc.validation.postures_per_chain
        tick = self.progress("validation", int(MAX_ATTEMPTS_FACTOR * n) * len(rows))  # at most
        touch = touch_validation(players, rows, models, self.work, self.seed,
                                 self.keys["validation"], wanted=n, progress=tick,
                                 compliance=self.belief_compliance())
        pose6d = pose6d_validation(build_model(self.bench), models,
                                   self.sc.validation.pose6d_postures, self.seed + 5)
        return ValidationResult(touch, pose6d)

    # ---- helpers -------------------------------------------------------------------------

    def truth(self) -> GeometricErrors:
        return self.results["truth"].errors

    def choosers(self, selection: SelectionResult) -> dict:
        """How each chain replaces a failed contact (``[selection] replacement``)."""
        if self.sc.selection.replacement == "next_ranked":
            return {s: next_ranked(c.ranked_rows) for s, c in selection.chains.items()}
        from planecal.calib.design.pool import load_pool
        from planecal.selection import model_information

        path = self.work.path("pool", "pool.npz")
        postures = load_pool(path).postures(path)
        out = {}
        for s in selection.chains:
            rows, info = model_information(postures, s, self.sc.selection.weighting)
            out[s] = largest_gain(info, rows)
        return out

    def noise_models(self) -> tuple[NoiseModel, NoiseModel]:
        """The identification's noise model of one recorded contact, and the encoder noise
        alone of a held posture (what the true model's validation error comes from)."""
        noise = self.sc.identification.noise(self.sc.experiment,
                                             self.contact_options.samples_averaged)
        return noise, NoiseModel(noise.encoder_sigma_rad, noise.encoder_resolution_rad)

    def belief_compliance(self) -> dict[str, dict[str, float]] | None:
        """With the elastic model kept: the compliances [rad/(N m)] that the calibrated and the
        true models believe in (the validation plans each posture with their deflection; the
        floor is then the true model with its flexibility). None for the geometric model."""
        ident = self.results["identification"].result
        if ident.get("model") != "elastic":  # asked for, or kept by the compliance test
            return None
        model = build_elastic_model(self.bench)
        return {"calibrated": dict(ident["compliance_rad_per_nm"]),
                "truth": self.true_compliance(model)}

    def belief_models(self) -> dict[str, GeometricErrors]:
        ident = self.results["identification"].errors
        return {"nominal": GeometricErrors.zero(), "calibrated": ident, "truth": self.truth()}

    def players(self) -> Players:
        """The campaign's contact players on the true robot (``workers`` processes, started
        once for the experiment and the validation; `close` ends them)."""
        if self._players is None:
            from planecal.calib.design.pool import load_pool

            pool = load_pool(self.work.path("pool", "pool.npz"))
            spec = RobotSpec.of(self.truth(), self.bench, self.sc.experiment, pool,
                                self.contact_options, self.sc.candidates.motion_limits())
            self._players = Players(spec, self.workers)
        return self._players

    def close(self) -> None:
        """End the worker processes, if any were started."""
        if self._players is not None:
            self._players.close()
            self._players = None

    # ---- the whole campaign --------------------------------------------------------------

    def run(self) -> dict[str, object]:
        t0 = time.perf_counter()
        r = self.results
        try:
            r["truth"] = self._stage("truth", self.truth_stage)
            r["pool"] = self._stage("pool", self.pool_stage)
            r["identifiability"] = self._stage("identifiability", self.identifiability_stage)
            r["selection"] = self._stage("selection", self.selection_stage)
            r["experiment"] = self._stage("experiment",
                                          lambda: self.experiment_stage(r["selection"]))
            r["identification"] = self._stage("identification", self.identification_stage)
            r["validation"] = self._stage("validation", self.validation_stage)
        finally:
            self.close()
        self.timings["total_this_run"] = time.perf_counter() - t0
        return r
