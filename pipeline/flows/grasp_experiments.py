"""The grasp-stability experiment flows (TRO paper Section V): `grasp-exp-objects`,
`grasp-exp-samples`, `grasp-exp-primitives` and `grasp-exp-hierarchy`, one wiring with the
experiments each config names."""

from __future__ import annotations

import json
from dataclasses import asdict

from pipeline.configs import GraspExpConfig
from pipeline.flows.grasping import grasp_sim
from pipeline.run import RunContext
from stages.grasp.evaluate import FEATURE_SETS
from stages.grasp.experiments import HMM_CLASSIFIERS, evaluate_grasps, select_hmm, summarise_grasps
from stages.grasp.label_ceiling import label_ceiling_stage

TITLES = {"grasp-exp-objects": "Stability classification on known and unknown objects",
          "grasp-exp-samples": "Stability classification against the number of grasps",
          "grasp-exp-primitives": "Classifiers of a primitive judging natural objects",
          "grasp-exp-hierarchy": "Stability classification along the information hierarchy",
          "grasp-exp-klr": "Stability from touch, pose or both, about demonstrated grasps"}


def grasp_experiment(ctx: RunContext, config: GraspExpConfig) -> None:
    """grasps (simulated, or `--from` recordings) → extract → select-hmm[CLASSIFIER/FEATURES] (with
    `hmm_selection=all`) → evaluate-grasps[EXPERIMENT/CLASSIFIER/FEATURES] for each of the config's
    experiments, fanned out (with `hmm_selection=nested`, each training fold chooses its HMM
    structure) → grasp-summary → report."""
    classify_grasps(ctx, grasp_sim(ctx, config), config, TITLES.get(ctx.flow, "Grasp stability"))


def classify_grasps(ctx: RunContext, tables: dict, config: GraspExpConfig, title: str) -> None:
    """The config's experiments on extracted grasp `tables`: select-hmm, evaluate-grasps, grasp-summary,
    and label-ceiling (how much the grasps' final states decide their labels)."""
    inputs = {"grasp_sequences": [tables["tables/grasp_sequences.parquet"]],
              "grasps": [tables["tables/grasps.parquet"]]}
    tests = [(classifier, features) for classifier in config.classifiers
             for features in config.features or FEATURE_SETS[classifier] if features in FEATURE_SETS[classifier]]
    objects = list(config.objects)  # of a `--from` run's grasps, those the config names
    structures = hmm_structures(ctx, config, inputs, tests, objects)
    nested = config.hmm_selection == "nested" and not config.hmm_states
    ceiling = ctx.submit("label-ceiling", label_ceiling_stage,
                         {"objects": objects, "folds": config.folds, "seed": config.seed,
                          "shake": asdict(config.shake)}, inputs)
    handles = []
    for experiment in config.experiments:
        for classifier, features in tests:
            handles.append(ctx.submit(
                f"evaluate-grasps[{experiment}/{classifier}/{features}]", evaluate_grasps,
                {"experiment": experiment, "classifier": classifier, "features": features, "folds": config.folds,
                 "seed": config.seed, "objects": objects,
                 "sizes": list(config.sizes) if experiment == "samples" else [],
                 "settings": structures.get((classifier, features), {}),
                 "select_per_class": config.hmm_select_per_class if nested else 0}, inputs))
    parts = [path for output in ctx.wait(handles, label="evaluate-grasps") for path in output.values()]
    ctx.wait([ceiling])
    ctx.run("grasp-summary", summarise_grasps, {"title": title},
            {"results": [p for p in parts if p.name.startswith("grasp_results-")],
             "scores": [p for p in parts if p.name.startswith("grasp_scores-")]})


def hmm_structures(ctx: RunContext, config: GraspExpConfig, inputs: dict, tests: list, objects: list[str]) -> dict:
    """(classifier, features) → the HMM pair's states and mixtures: the config's, or, when it sets
    none (0) and `hmm_selection=all`, one `select-hmm` stage per HMM classifier and feature set over
    all the grasps; nothing with nested selection (each fold chooses)."""
    hmms = [(classifier, features) for classifier, features in tests if classifier in HMM_CLASSIFIERS]
    if config.hmm_states and config.hmm_mix:
        return {test: {"n_states": config.hmm_states, "n_mix": config.hmm_mix} for test in hmms}
    if config.hmm_selection == "nested":
        return {}
    handles = [ctx.submit(f"select-hmm[{classifier}/{features}]", select_hmm,
                          {"topology": HMM_CLASSIFIERS[classifier], "features": features, "seed": config.seed,
                           "objects": objects, "per_class": config.hmm_select_per_class}, inputs)
               for classifier, features in hmms]
    chosen = {}
    for test, output in zip(hmms, ctx.wait(handles, label="select-hmm") if handles else []):
        [path] = output.values()
        structure = json.loads(path.read_text())
        chosen[test] = {"n_states": structure["n_states"], "n_mix": structure["n_mix"]}
    return chosen
