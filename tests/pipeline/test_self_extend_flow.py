"""`push-self-extend` end to end at a tiny size: every table, the library it ends with, Rerun.

Four pushes per module are far too few for the science (the flow's defaults are for that); what
is asserted is the wiring: every push of the sequence met once and in order, the baselines
trained on exactly the pushes seen before, one created module per creation, calibration on the
validation pushes, both exploration policies on every known object.
"""

import json

import numpy as np
import pandas as pd
import pytest

from pipeline import config as configlib
from pipeline.configs import SelfExtendConfig
from pipeline.engine import run_flow
from schemas.errors import InputError
from stages.common.rerun_log import summarize_rrd, verify_rrd
from stages.push.exploration import POLICIES
from stages.push.library_stages import trials_of

TINY = ["known=[box,polyflap]", 'new=["datasets/objects/wedge.obj",small_box]', "sequence=[box,wedge,wedge]", "pushes_per_visit=1",
        "library_trials=4", "validation_trials=2", "held_out_trials=1", "pool_trials=2", "candidates=2", "sessions=1", "batch_size=6",
        "n_points=30", "popsize=2", "maxiter=4"]


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    config = configlib.to_dict(configlib.resolve(SelfExtendConfig, overrides=TINY))
    return run_flow("push-self-extend", config, tmp_path_factory.mktemp("self-extend") / "run", show_progress=False)


def table(run, name):
    return pd.read_parquet(run / "tables" / f"{name}.parquet")


def test_every_push_of_the_sequence_is_met_in_order_with_its_baselines(run):
    results = table(run, "self_extend_results")
    assert results["order"].tolist() == [0, 1, 2] and results["visit"].tolist() == [0, 1, 2]
    assert results["object"].tolist() == ["box", "wedge", "wedge"]
    assert results["known"].tolist() == [True, False, False]
    assert results["pushes_seen"].tolist() == [0, 0, 1]  # of the same object, over visits
    first = results["pushes_seen"] == 0  # nothing to train scratch or transfer on yet
    assert results.loc[first, ["E_av_norm_scratch", "E_av_norm_transfer"]].isna().all().all()
    assert results.loc[~first, ["E_av_norm_scratch", "E_av_norm_transfer"]].notna().all().all()
    assert results[["E_av_norm_mixture", "E_av_norm_oracle"]].notna().all().all()
    assert np.allclose(results["weight_top"].iloc[0], 0.5)  # a uniform start over the two modules
    created = int(results["created"].sum())
    assert results["modules"].iloc[-1] == 2 + created
    library = json.loads((run / "models" / "library-final" / "library.json").read_text())["modules"]
    assert [m["name"] for m in library][:2] == ["box", "polyflap"]
    assert [m["origin"] for m in library] == ["trained"] * 2 + ["created"] * created
    assert sum(m["pushes"] for m in library) >= 2 * 4  # refined pushes are added, never dropped
    final = json.loads((run / "models" / "contexts-final.json").read_text())
    assert set(final["thresholds"]) >= {"box", "polyflap", "*"} and final["temperature"] > 0
    assert set(final["thresholds"]) - {"box", "polyflap", "*"} <= {m["name"] for m in library[2:]}  # created ones
    assert results.loc[first, "transfer_from"].eq("").all()
    assert results.loc[~first, "transfer_from"].isin(["box", "polyflap"]).all()  # one module of the library
    assert results["closest_known"].tolist()[0] == "polyflap"  # a known object's closest is another's module
    assert results["closest_known"].iloc[1] == results["closest_known"].iloc[2] in ("box", "polyflap")
    assert results["E_av_norm_closest_known"].notna().all()
    scores = table(run, "self_extend_scores")  # every module judges each push of a visit without its own module
    judged = scores.groupby("order")["module"].apply(list)
    assert judged.loc[0] == ["box", "polyflap"] and 1 in judged.index
    assert all(len(judged.loc[order]) == results["modules"].iloc[order] - results["created"].iloc[order]
               for order in judged.index)


def test_transfer_and_scratch_are_judged_on_held_out_pushes_of_the_new_object(run):
    curve = table(run, "self_extend_transfer")
    assert set(curve["object"]) == {"wedge"}  # the small box is new but never met in the sequence
    own = curve[curve["judged"] == "wedge"]
    assert own["pushes_seen"].tolist() == [1, 1, 1]  # one push a visit
    assert sorted(own["model"]) == ["oracle", "scratch", "transfer"] and (curve["held_out"] == 1).all()
    assert curve["E_av_norm_mean"].notna().all() and curve["E_av_norm_sem"].isna().all()  # one held-out push
    sources = own.set_index("model")["transfer_from"]
    assert sources["oracle"] == sources["scratch"] == "" and sources["transfer"] in ("box", "polyflap")
    other = curve[curve["judged"] == "small_box"].set_index("model")  # the other new object, by the learner's kind
    assert sorted(other.index) == ["oracle", "transfer"] and other.loc["transfer", "transfer_from"] == sources["transfer"]
    assert not np.isclose(other.loc["oracle", "E_av_norm_mean"], own.set_index("model").loc["oracle", "E_av_norm_mean"])
    trials = table(run, "trials")
    held_out = trials.loc[trials["dataset"] == "held_out", "object"]
    assert sorted(held_out) == ["small_box", "wedge"]


def test_creations_are_judged_by_the_new_objects_held_out_scores(run):
    separation = table(run, "self_extend_separation")
    assert separation["object"].eq("wedge").all()  # the held-out push of the new object met in the sequence
    assert sorted(separation["module"]) == ["box", "oracle", "polyflap"]
    summary = table(run, "self_extend_summary").set_index("object")
    contexts = json.loads((run / "models" / "contexts.json").read_text())
    assert np.allclose(summary["known_spread"], contexts["spread"][0])
    wedge = summary.loc["wedge"]
    scores = separation.set_index("module")["score"]
    if scores.notna().all():
        assert wedge["best_known"] == scores.drop("oracle").idxmax()
        assert wedge["separable"] == (scores["oracle"] - scores.drop("oracle").max() > wedge["known_spread"])
    assert wedge["miss"] == (wedge["separable"] and wedge["modules_created"] == 0)
    box = summary.loc["box"]
    assert not box["separable"] and not box["miss"] and box["false_creations"] == box["modules_created"]


def test_calibration_is_chosen_on_the_validation_pushes(run):
    validation = table(run, "self_extend_validation")
    assert sorted(validation["object"]) == ["box", "box", "polyflap", "polyflap"]
    thresholds = table(run, "self_extend_thresholds")
    assert set(thresholds["module"]) == {"box", "polyflap", "*"} and set(thresholds["pushes"]) == {1}
    contexts = json.loads((run / "models" / "contexts.json").read_text())
    assert set(contexts["densities"]) == {"box", "polyflap", "*"} and 0 < contexts["temperature"] <= 1
    assert contexts["rate"] == SelfExtendConfig().false_creation_rate
    posteriors = table(run, "self_extend_posteriors")
    sums = posteriors.groupby(["order", "window"])["posterior"].sum()
    assert np.allclose(sums, 1.0)


def test_both_exploration_policies_run_on_every_known_object(run):
    summary = table(run, "self_extend_exploration_summary")
    assert set(zip(summary["object"], summary["policy"])) == {
        (o, p) for o in ("box", "polyflap") for p in POLICIES}
    assert (summary["pushes_mean"] >= 1).all() and (summary["pushes_mean"] <= 2).all()
    comparison = table(run, "self_extend_exploration_comparison").set_index("object")
    assert (comparison.loc["all", "sessions"] == 2).all() and set(comparison["policy"]) == set(POLICIES) - {"random"}
    assert comparison[["fewer", "same", "more"]].sum(axis=1).tolist() == comparison["sessions"].tolist()
    for figure in ("self_extend_exploration.png", "self_extend_transfer.png"):
        assert (run / "figures" / figure).stat().st_size > 1000


def test_rerun_shows_the_posterior_and_every_push(run):
    path = run / "rerun" / "self_extend.rrd"
    verify_rrd(path)
    entities = summarize_rrd(path).entity_paths
    assert {"/posterior/box", "/posterior/polyflap", "/events"} <= set(entities)
    assert any(e.startswith("/world/push_002/") for e in entities)


def test_bad_configs_name_the_key():
    for overrides, key in ((["sequence=[box,teapot]"], "sequence"), (["known=[box]"], "known"),
                           (["held_out_trials=0"], "held_out_trials"),
                           (['new=["nowhere/teapot.obj"]'], "new"), (["candidates=40"], "candidates"),
                           (["family=inside"], "family")):
        with pytest.raises(InputError) as error:
            configlib.resolve(SelfExtendConfig, overrides=overrides).validate()
        assert error.value.field == key, overrides


def test_recordings_without_the_flows_data_sets_are_refused_by_name(run):
    tables = {name: [run / "tables" / f"{name}.parquet"] for name in ("push_steps", "trials")}
    assert [t.model.name for t in trials_of(tables, "sequence", "wedge")] == ["wedge", "wedge"]
    with pytest.raises(InputError, match="no trials of data set 'library' with object 'teapot'") as error:
        trials_of(tables, "library", "teapot")
    assert error.value.field == "dataset" and "trials.parquet" in error.value.source
