"""`push-self-extend`: the self-extending learner over a sequence of known and new objects."""

from __future__ import annotations

from dashboards.blueprints import FLOW_BLUEPRINTS
from pipeline.configs import SelfExtendConfig
from pipeline.flows.recordings import DatasetPart, recordings_from, simulate_parts
from pipeline.run import RunContext
from stages.push.exploration import explore
from stages.push.extract import extract_push
from stages.push.library_stages import fit_module, gather_library, judge_pushes
from stages.push.object_files import DEFAULT_MASS
from stages.push.object_registry import register_object
from stages.push.self_extend import baselines, calibrate, self_extend
from stages.push.self_extend_summary import summarise

# First trial id of each data set, so that no two pushes of the run share one (nor a seed).
FIRST_IDS = {"library": 0, "oracle": 1_000_000, "validation": 2_000_000, "pool": 3_000_000, "sequence": 4_000_000,
             "held_out": 5_000_000}
PER_OBJECT = 10_000


def visit_ids(config: SelfExtendConfig) -> list[list[int]]:
    """Trial ids of the sequence, one list per visit, in the order the learner meets them."""
    return [[FIRST_IDS["sequence"] + visit * PER_OBJECT + k for k in range(config.pushes_per_visit)]
            for visit in range(len(config.sequence))]


def dataset_parts(config: SelfExtendConfig, known: list[str], new: list[str]) -> list[DatasetPart]:
    """Every data set of the run (see `stages.push.self_extend`)."""
    def block(dataset: str, objects: list[str], count: int) -> list[DatasetPart]:
        return [DatasetPart(dataset, name, config.family,
                            [FIRST_IDS[dataset] + i * PER_OBJECT + k for k in range(count)])
                for i, name in enumerate(objects)]

    return [*block("library", known, config.library_trials), *block("oracle", new, config.library_trials),
            *block("validation", known, config.validation_trials), *block("pool", known, config.pool_trials),
            *[DatasetPart("sequence", name, config.family, ids)
              for name, ids in zip(config.sequence, visit_ids(config))],
            *block("held_out", new, config.held_out_trials)]


def register_meshes(config: SelfExtendConfig) -> None:
    """The new objects given as mesh files, registered by name so that every stage loads them."""
    for name, path in config.mesh_files().items():
        register_object(name, path.read_bytes(), DEFAULT_MASS, path.name)


def push_self_extend(ctx: RunContext, config: SelfExtendConfig) -> None:
    """simulate → extract → then `learn_and_extend` → report."""
    register_meshes(config)
    episodes = recordings_from(ctx) if ctx.from_dir is not None else simulated(ctx, config)
    tables = ctx.run("extract", extract_push, {"blueprint": FLOW_BLUEPRINTS["push-exp"], "camera_trials": 0},
                     {"episodes": episodes})
    learn_and_extend(ctx, config, tables)


def simulated(ctx: RunContext, config: SelfExtendConfig) -> list:
    """The recordings of every data set of the run, simulated."""
    names = config.object_names()
    return simulate_parts(ctx, dataset_parts(config, [names[e] for e in config.known], [names[e] for e in config.new]),
                          config)


def learn_and_extend(ctx: RunContext, config: SelfExtendConfig, tables: dict) -> None:
    """module[OBJECT] → module-library → judge[validation:OBJECT] → calibrate-contexts → judge[pool:OBJECT] →
    self-extend, baselines[OBJECT], explore → self-extend-summary, on the extracted tables of the run."""
    names = config.object_names()
    known, new = [names[e] for e in config.known], [names[e] for e in config.new]
    data = {"push_steps": [tables["tables/push_steps.parquet"]], "trials": [tables["tables/trials.parquet"]]}
    radius = config.world.finger_radius
    params = {"finger_radius": radius, "popsize": config.popsize, "maxiter": config.maxiter,  # every module's
              "tuning_pushes": config.tuning_pushes}
    objects = known + new
    modules = ctx.wait([ctx.submit(f"module[{name}]", fit_module,
                                   {"object": name, "dataset": "library" if name in known else "oracle",
                                    "params": params}, data) for name in objects], label="module")
    module_of = {name: output[f"parts/module-{name}.joblib"] for name, output in zip(objects, modules)}
    library = {"library": sorted(ctx.run("module-library", gather_library, {},
                                         {"modules": [module_of[name] for name in known]}).values())}

    def judge(dataset: str, predict: bool) -> list:
        return [ctx.submit(f"judge[{dataset}:{name}]", judge_pushes,
                           {"dataset": dataset, "object": name, "finger_radius": radius, "predict": predict},
                           {**data, **library}) for name in known]

    validation = [path for output in ctx.wait(judge("validation", True), label="judge") for path in output.values()]
    calibration = ctx.run("calibrate-contexts", calibrate,
                          {"false_creation_rate": config.false_creation_rate, "max_visit": config.pushes_per_visit},
                          {**data, "judged": validation})
    contexts = {"calibration": [calibration["models/contexts.json"]]}
    visits = visit_ids(config)
    common = {"params": params, "n_points": config.n_points, "seed": config.seed}
    learner = ctx.submit("self-extend", self_extend,
                         {"visits": visits, "blueprint": FLOW_BLUEPRINTS["push-self-extend"], **common},
                         {**data, **library, **contexts})
    base = [ctx.submit(f"baselines[{name}]", baselines,
                       {"object": name, "visits": visits, "curve_pushes": config.pushes_per_visit if name in new else 0,
                        "others": [other for other in new if other != name] if name in new else [], **common},
                       {**data, **library, **contexts, "oracle": [module_of[name]]})
            for name in dict.fromkeys(config.sequence)]
    pool = [path for output in ctx.wait(judge("pool", True), label="judge") for path in output.values()]
    explored = ctx.submit("explore", explore, {"sessions": config.sessions, "candidates": config.candidates,
                                               "seed": config.seed, "finger_radius": radius},
                          {**data, **contexts, "judged": pool, "spread": validation})
    learned, *based = ctx.wait([learner, *base], label="self-extend")
    ctx.wait([explored], label="explore")
    ctx.run("self-extend-summary", summarise, {},
            {"learner": [learned["parts/learner.parquet"]],
             "baselines": [path for output in based for key, path in output.items() if "/baselines-" in key],
             "transfer": [path for output in based for key, path in output.items() if "/transfer-" in key],
             "separation": [path for output in based for key, path in output.items() if "/separation-" in key],
             **contexts})

