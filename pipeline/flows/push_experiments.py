"""The push paper's experiments (Table I): `push-exp1` … `push-exp5` and `push-linked`.

Each experiment is data: which objects and push families make its training data set and, for
the transfer experiments, its test data set. The flow simulates them (or re-uses `--from`
recordings), extracts the tables and evaluates every predictor.
"""

from __future__ import annotations

from dataclasses import dataclass

from dashboards.blueprints import FLOW_BLUEPRINTS
from pipeline.configs import PushExperimentConfig
from pipeline.flows.evaluation import evaluate_predictors, expert_settings
from pipeline.flows.recordings import DatasetPart, recordings_from, simulate_parts
from pipeline.run import RunContext
from stages.push.extract import extract_push

TEST_IDS = 10_000_000  # test trials are numbered from here, so no id is shared with training


@dataclass(frozen=True)
class Source:
    """One object and push family of a data set; its share of the set's trials."""

    object: str
    family: str
    flange_angles: tuple[float, float] | None = None


@dataclass(frozen=True)
class Experiment:
    """What an experiment learns from and what it is tested on (None: cross-validation)."""

    name: str
    train: tuple[Source, ...]
    test: tuple[Source, ...] | None = None


EXPERIMENTS = {
    "push-exp1": Experiment("exp1", (Source("polyflap", "random"),)),
    "push-exp2": Experiment("exp2", (Source("small_box", "random"),)),
    "push-exp3": Experiment("exp3", (Source("polyflap", "outside_orthogonal"), Source("polyflap", "outside_oblique")),
                            (Source("polyflap", "inside"),)),
    "push-exp4": Experiment("exp4", (Source("polyflap", "random"),), (Source("box", "random"),)),
    # The paper does not give the range of flange angles; 60–120° spans acute to obtuse Ls.
    "push-exp5": Experiment("exp5", (Source("polyflap", "downward", (60.0, 120.0)),)),
    "push-linked": Experiment("linked", (Source("cylinder", "random"), Source("box", "random")),
                              (Source("linked_cylinders", "random"),)),
}


def parts(dataset: str, sources: tuple[Source, ...], count: int, first_id: int) -> list[DatasetPart]:
    """Split `count` trials over the sources, interleaved by id, so that the first N trials of the
    data set (a smaller training set) draw on every source alike."""
    return [DatasetPart(dataset, source.object, source.family,
                        [first_id + i for i in range(index, count, len(sources))],
                        list(source.flange_angles) if source.flange_angles else None)
            for index, source in enumerate(sources)]


def push_experiment(ctx: RunContext, config: PushExperimentConfig) -> None:
    """simulate (training and test sets) → extract → predict and model per predictor → evaluate → report."""
    experiment = EXPERIMENTS[ctx.flow]
    if ctx.from_dir is not None:
        episodes = recordings_from(ctx)
    else:
        datasets = parts("train", experiment.train, max(config.trials), 0)
        if experiment.test is not None:
            datasets += parts("test", experiment.test, config.test_trials, TEST_IDS)
        episodes = simulate_parts(ctx, datasets, config)
    blueprint = FLOW_BLUEPRINTS["push-exp"]
    tables = ctx.run("extract", extract_push, {"blueprint": blueprint, "camera_trials": 0}, {"episodes": episodes})
    evaluate_predictors(ctx, tables, experiment=experiment.name, predictors=list(config.predictors),
                        train_sizes=list(config.trials), folds=config.folds, n_points=config.n_points,
                        seed=config.seed, finger_radius=config.world.finger_radius, train_dataset="train",
                        test_dataset="test" if experiment.test is not None else None,
                        rerun_trials=config.rerun_trials, horizon_trials=config.horizon_trials, blueprint=blueprint,
                        settings=expert_settings(config.tuning_pushes))
