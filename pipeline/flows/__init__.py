"""The registry of flows: name, one-line help, config class and body.

Importing this module does not import Prefect, so the CLI can list flows and reject bad input
before paying for Prefect's start-up.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Callable

from pathlib import Path

from pipeline.checks import check_camera_recordings, check_grasp_recordings, check_push_recordings
from pipeline.configs import (DemoConfig, Exp1Config, Exp2Config, GraspClosedLoopConfig, GraspExpConfig, GraspHierarchyConfig,
                              GraspKlrConfig, GraspPrimitivesConfig, GraspRealConfig, GraspSamplesConfig, GraspSimConfig,
                              ImportBts3Config, ImportMitPushConfig, PushAblationConfig, PushExperimentConfig, PushRealConfig, PushSimConfig,
                              SelfExtendConfig, TrackBootstrapConfig, TrackConfig, TrackExpConfig)
from schemas.errors import InputError


@dataclass(frozen=True)
class FlowSpec:
    """A flow: what it is called, what it does, what config it takes and where its body lives."""

    name: str
    help: str
    config: type
    body: str  # "module:function", imported only when the flow runs
    check_from: Callable[[Path], None] | None = None  # validates a `--from` run folder early
    template: str | None = None  # report template in dashboards/reports/ (default: the flow's name)
    needs_from: bool = False  # only re-processes recordings: `--from` is required

    def load_body(self) -> Callable:
        """The flow body `fn(ctx, config)`."""
        module, _, function = self.body.partition(":")
        return getattr(importlib.import_module(module), function)


FLOWS = {
    spec.name: spec
    for spec in (
        FlowSpec("demo", "the whole system on a few simulated box pushes: simulate, record, extract, "
                         "predict, evaluate, report, Rerun", DemoConfig, "pipeline.flows.demo:demo",
                 check_push_recordings),
        FlowSpec("push-sim", "record random robot pushes of one object (camera optional) to MCAP and tables",
                 PushSimConfig, "pipeline.flows.push_sim:push_sim", check_push_recordings),
        *(FlowSpec(name, help, config, "pipeline.flows.push_experiments:push_experiment", check_push_recordings,
                   template="push-experiment")
          for name, help, config in (
              ("push-exp1", "push paper exp 1: polyflap, 9/90/900 trials; multi-expert, regression, physics",
               Exp1Config),
              ("push-exp2", "push paper exp 2: small box, 9/90/450 trials; multi-expert, regression", Exp2Config),
              ("push-exp3", "push paper exp 3: train on outside pushes of a polyflap, test on inside pushes",
               PushExperimentConfig),
              ("push-exp4", "push paper exp 4: train on the polyflap, test on a box (a new shape)",
               PushExperimentConfig),
              ("push-exp5", "push paper exp 5: polyflaps of random flange angle, downward pushes",
               PushExperimentConfig),
              ("push-linked", "push paper annex: train on a cylinder and a box, test on linked cylinders",
               PushExperimentConfig),
          )),
        FlowSpec("push-ablation", "which parts of the product of experts help: global only, + contact, + shape, "
                                  "and each addition to the paper's KDE experts switched off, on the same pushes "
                                  "of exp 1 and exp 3", PushAblationConfig, "pipeline.flows.ablation:push_ablation",
                 check_push_recordings),
        FlowSpec("push-self-extend", "a module library meets known and new objects one visit at a time: identify "
                                     "the context of each push, refine or add modules; exploration by expected "
                                     "information and module disagreement vs random", SelfExtendConfig,
                 "pipeline.flows.self_extend:push_self_extend", check_push_recordings),
        FlowSpec("track", "replay the camera episodes of --from DIR through the trackers (static, learned, "
                          "sampling, pure prediction)", TrackConfig, "pipeline.flows.tracking:track",
                 check_camera_recordings, needs_from=True),
        FlowSpec("track-exp", "tracker paper experiments: accuracy, occlusion, blur, occlusion with blur; "
                              "with and without the learned motion model", TrackExpConfig,
                 "pipeline.flows.tracking:track_exp", check_push_recordings),
        FlowSpec("track-bootstrap", "the tracker learns its motion model from its own tracks of filmed pushes, no "
                                    "ground truth: static first, then each round's model, against static and a "
                                    "model learned from the truth", TrackBootstrapConfig,
                 "pipeline.flows.tracking:track_bootstrap", check_push_recordings),
        FlowSpec("grasp-sim", "balanced stable and unstable grasps of each object by the three-finger hand with "
                              "tactile pads: simulate, label by the physical test, record, extract", GraspSimConfig,
                 "pipeline.flows.grasping:grasp_sim", check_grasp_recordings),
        *(FlowSpec(name, help, config, "pipeline.flows.grasp_experiments:grasp_experiment", check_grasp_recordings)
          for name, help, config in (
              ("grasp-exp-objects", "grasp stability on known objects, unknown ones and all together (TRO Tables "
                                    "II, VII): AdaBoost, SVM, HMM pairs, KLR; with and without joints",
               GraspExpConfig),
              ("grasp-exp-samples", "grasp stability against the number of grasps learnt from, 50 to 200 (TRO "
                                    "Tables I, VI)", GraspSamplesConfig),
              ("grasp-exp-primitives", "classifiers trained on a primitive shape judge natural objects (TRO "
                                       "Tables III, VIII)", GraspPrimitivesConfig),
              ("grasp-exp-hierarchy", "the information hierarchy on simulated grasps, with log-likelihood-ratio "
                                      "histograms, and primitives judging natural objects (TRO Tables IV, V, "
                                      "IX, X; Fig. 11)", GraspHierarchyConfig),
              ("grasp-exp-klr", "kernel logistic regression on touch and pose: grasps explored about seed grasps "
                                "of a detergent bottle and a coffee pot, and along a box's top edge (IROS Table I, "
                                "IV-B)", GraspKlrConfig),
          )),
        FlowSpec("grasp-closed-loop", "the box-decomposition grasp planner with online stability assessment on "
                                      "held-out objects: analytic vs executed stability (ICRA Tables I, II), "
                                      "calibration, and open-loop vs classifier-assessed re-grasping",
                 GraspClosedLoopConfig, "pipeline.flows.grasp_closed_loop:grasp_closed_loop"),
        FlowSpec("import-mit-push", "import the MIT pushing data set (real pushes, motion capture) into push "
                                    "recordings and tables: planar poses as SE(3), shapes registered as objects",
                 ImportMitPushConfig, "pipeline.flows.imports:import_mit_push_flow"),
        FlowSpec("import-bts3", "import the BTS3 grasp stability set (real BioTac SP electrodes, palm down and "
                                "side; Zapata-Impata et al. 2018) into touch recordings and tables",
                 ImportBts3Config, "pipeline.flows.imports:import_bts3_flow"),
        FlowSpec("grasp-real", "the papers' one-shot stability classifiers (AdaBoost, SVM, KLR) on the real BTS3 "
                               "grasps: stratified 10-fold and objects held out; palm down, side, both",
                 GraspRealConfig, "pipeline.flows.real:grasp_real"),
        FlowSpec("push-real", "the forward models (product of experts, single expert, LWPR, physics, references) "
                              "on the real MIT pushes: 10-fold over the training shapes, and a new shape",
                 PushRealConfig, "pipeline.flows.real:push_real"),
    )
}


def get_flow(name: str) -> FlowSpec:
    """The flow called `name`, or an error listing the known ones."""
    if name not in FLOWS:
        raise InputError(f"unknown flow '{name}' (known: {', '.join(sorted(FLOWS))})", source="flow")
    return FLOWS[name]
