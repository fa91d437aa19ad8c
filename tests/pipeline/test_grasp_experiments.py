"""The grasp-stability experiment flows on a small recorded data set, and the splits they test by."""

import numpy as np
import pandas as pd
import pytest

from pipeline import config as configlib
from pipeline.configs import GraspExpConfig, GraspKlrConfig, GraspSamplesConfig
from pipeline.engine import run_flow
from pipeline.grasp_report import directions, paper_comparison, paper_tables
from schemas.errors import InputError
from stages.grasp.experiments import summarise
from stages.grasp.features import GraspData
from stages.grasp.splits import hierarchy_level, splits


def data_of(objects, strategies=None, per_object=8):
    grasps = pd.DataFrame({"object": np.repeat(objects, per_object),
                           "strategy": np.repeat(strategies or ["side"] * len(objects), per_object),
                           "stable": [True, False] * (per_object // 2) * len(objects)})
    grasps["grasp"] = [f"g{i}" for i in range(len(grasps))]
    return GraspData(grasps, [np.zeros((2, 43))] * len(grasps))


def test_known_unknown_and_all_split_the_objects_as_the_paper_did():
    data = data_of(["a", "b"])
    objects = data.grasps["object"].to_numpy()
    known = list(splits(data, "known", 2, 0))
    assert [(t.node, t.trained_on, t.fold) for t in known] == [("a", "own", 0), ("a", "own", 1), ("b", "own", 0),
                                                               ("b", "own", 1)]
    for t in known:
        assert set(objects[t.train]) == set(objects[t.test]) == {t.node} and not np.any(t.train & t.test)
        assert data.labels[t.test].mean() == 0.5  # stratified
    unknown = list(splits(data, "unknown", 2, 0))
    assert [(t.node, t.trained_on, t.train.sum(), t.test.sum()) for t in unknown] == [("a", "others", 8, 8),
                                                                                     ("b", "others", 8, 8)]
    assert all(set(objects[t.test]) == {t.node} != set(objects[t.train]) for t in unknown)
    pooled = list(splits(data, "all", 4, 0))
    assert len(pooled) == 4 and sum(t.test.sum() for t in pooled) == 16 and {t.trained_on for t in pooled} == {"all"}
    with pytest.raises(InputError, match="fewer than the 5 folds"):
        list(splits(data, "known", 5, 0))


def test_the_samples_experiment_draws_balanced_subsets_of_each_size():
    data = data_of(["a"], per_object=40)
    tests = list(splits(data, "samples", 2, 0, sizes=(10, 40)))
    assert [(t.samples, t.fold) for t in tests] == [(10, 0), (10, 1), (40, 0), (40, 1)]
    small = tests[0].train | tests[0].test
    assert small.sum() == 10 and data.labels[small].mean() == 0.5
    assert (tests[2].train | tests[2].test).all()
    again = list(splits(data, "samples", 2, 0, sizes=(10, 40)))
    assert all((t.test == u.test).all() for t, u in zip(tests, again))  # same seed, same subsets
    with pytest.raises(InputError, match="field 'sizes'.*fewer than half of 50"):
        list(splits(data, "samples", 2, 0, sizes=(50,)))


def test_primitives_are_tested_on_the_natural_objects_of_their_own_strategy():
    data = data_of(["cylinder", "box", "bottle", "cylinder", "bottle", "sphere"],
                   ["side", "side", "side", "top", "top", "sphere"])
    tests = list(splits(data, "primitive", 2, 0))
    transfers = [(t.node, t.trained_on) for t in tests if t.trained_on != "own"]
    assert transfers == [("bottle/side", "box/side"), ("bottle/side", "cylinder/side"), ("bottle/side", "sphere/sphere"),
                         ("bottle/side", "primitives/side"), ("bottle/top", "cylinder/top")]  # the sphere's own: side
    nodes = data.grasps["object"] + "/" + data.grasps["strategy"]
    for t in tests:
        assert set(nodes[t.test]) == {t.node} and not np.any(t.train & t.test)
        if t.trained_on == "primitives/side":
            assert set(nodes[t.train]) == {"cylinder/side", "box/side", "sphere/sphere"}
    assert sum(t.trained_on == "own" for t in tests) == 4  # each natural node's own 2-fold check
    with pytest.raises(InputError, match="needs grasps of a primitive"):
        list(splits(data_of(["bottle", "cone"]), "primitive", 2, 0))


def test_the_hierarchy_goes_from_the_root_to_shape_and_approach():
    data = data_of(["cylinder", "box", "cylinder", "bottle"], ["spherical", "spherical", "side", "spherical"])
    tests = list(splits(data, "hierarchy", 2, 0))
    assert list(dict.fromkeys(t.node for t in tests)) == ["root", "box/spherical", "cylinder/spherical",
                                                           "cylinder/side"]
    root = tests[0].train | tests[0].test
    assert set(data.grasps["object"][root]) == {"cylinder", "box"} and set(data.grasps["strategy"][root]) == {
        "spherical"}
    assert [hierarchy_level(n) for n in ("root", "box/spherical", "cylinder/side")] == [1, 2, 3]
    with pytest.raises(InputError, match="field 'strategies'"):
        list(splits(data_of(["cylinder"]), "hierarchy", 2, 0))


def test_the_summary_averages_what_the_papers_average():
    results = pd.DataFrame([
        {"experiment": e, "node": n, "trained_on": t, "samples": s, "classifier": "svm", "features": "tactile",
         "fold": f, "rate": r}
        for e, n, t, s, f, r in [
            ("known", "a", "own", 8, 0, 0.9), ("known", "a", "own", 8, 1, 0.7), ("known", "b", "own", 6, 0, 0.6),
            ("hierarchy", "root", "own", 9, 0, 0.5), ("hierarchy", "box/spherical", "own", 4, 0, 0.6),
            ("hierarchy", "cylinder/spherical", "own", 4, 0, 0.8), ("hierarchy", "box/side", "own", 4, 0, 0.7),
            ("primitive", "bottle", "box", 8, 0, 0.6), ("primitive", "cone", "box", 6, 0, 0.8),
            ("primitive", "bottle", "own", 8, 0, 0.9)]])
    summary = summarise(results).set_index(["experiment", "node", "trained_on"])
    assert summary.loc[("known", "a", "own"), "rate"] == pytest.approx(0.8)
    assert summary.loc[("known", "mean", "own"), "rate"] == pytest.approx(0.7)  # over objects, not folds
    assert summary.loc[("hierarchy", "level2_mean", "own"), "rate"] == pytest.approx(0.7)
    assert summary.loc[("hierarchy", "level3_mean", "own"), "rate"] == pytest.approx(0.7)
    assert ("hierarchy", "mean", "own") not in summary.index
    assert summary.loc[("primitive", "mean", "box"), "rate"] == pytest.approx(0.7)
    assert "known > unknown" not in directions(summary.reset_index(), results)  # no unknown test in this run


def test_a_direction_holds_only_when_a_paired_test_says_so():
    rng = np.random.default_rng(0)
    rows = []
    for k, node in enumerate("abcdefgh"):
        for fold in range(4):
            for experiment, gap in (("known", 0.0), ("unknown", -0.15)):  # every object loses on transfer
                rows.append({"experiment": experiment, "node": node, "trained_on": "own" if experiment == "known"
                             else "others", "samples": 8, "classifier": "svm", "features": "tactile", "fold": fold,
                             "rate": 0.8 + gap + rng.normal(0.0, 0.02)})
            for features, gap in (("tactile+pose", 0.0), ("tactile", 0.05 * (-1) ** fold), ("pose", -0.3)):
                rows.append({"experiment": "known", "node": "detergent", "trained_on": "own", "samples": 8,
                             "classifier": "klr", "features": features, "fold": 4 * k + fold, "rate": 0.8 + gap})
    results = pd.DataFrame(rows)
    text = directions(summarise(results), results)
    assert "known > unknown (svm tactile; over objects): **holds**" in text
    assert "pose + tactile > pose alone (klr, detergent; over folds): **holds**" in text
    assert "pose + tactile > tactile alone (klr, detergent; over folds): **within noise**" in text
    flipped = results.assign(rate=np.where(results["experiment"] == "unknown", results["rate"] + 0.3, results["rate"]))
    assert "known > unknown (svm tactile; over objects): **reversed**" in directions(summarise(flipped), flipped)


def test_the_paper_tables_are_complete_and_compared_cell_by_cell():
    paper = paper_tables()
    assert set(paper["table"]) == {f"tro_{n}" for n in ("i", "ii", "iii", "iv", "v", "vi", "vii", "viii", "ix", "x")} | {
        "iros_i", "iros_edge"}
    known = paper[(paper["table"] == "tro_ii") & (paper["experiment"] == "known") & (paper["node"] != "mean")
                  & (paper["features"] == "tactile+joints")]
    assert known["rate"].mean() == pytest.approx(0.825, abs=0.001)  # the paper's own average
    summary = pd.DataFrame([{"experiment": "known", "node": "cylinder", "trained_on": "own", "samples": 20,
                             "classifier": "adaboost", "features": "tactile+joints", "folds": 2, "rate": 0.75,
                             "rate_std": 0.0},
                            {"experiment": "known", "node": "detergent", "trained_on": "own", "samples": 20,
                             "classifier": "adaboost", "features": "tactile+joints", "folds": 2, "rate": 0.5,
                             "rate_std": 0.0}])
    table = paper_comparison(summary, "tro_ii")
    assert "| cylinder | 75.0 (88.9) | — (90.3) |" in table and "| (ours only) detergent | 50.0 (—) |" in table
    assert "none of the tests" in paper_comparison(summary, "tro_iv")


def test_a_small_run_writes_the_results_the_summary_and_the_figures(tmp_path):
    config = configlib.to_dict(configlib.resolve(GraspExpConfig, overrides=[
        "objects=[cylinder,box]", "strategies=[side]", "per_class=3", "shards=1", "folds=3",
        "classifiers=[adaboost,klr,hmm_lr]", "experiments=[known,unknown]", "hmm_states=2", "hmm_mix=1"]))
    out = run_flow("grasp-exp-objects", config, tmp_path / "run", show_progress=False)
    results = pd.read_parquet(out / "tables" / "grasp_results.parquet")
    assert set(results["experiment"]) == {"known", "unknown"} and set(results["node"]) == {"cylinder", "box"}
    assert set(results["features"]) == {"tactile", "tactile+joints", "pose", "tactile+pose"}
    assert len(results) == 2 * 3 * 7 + 2 * 7  # known: objects x folds x feature sets; unknown: objects x sets
    assert results["rate"].between(0.0, 1.0).all()
    tested = results.groupby("experiment")["n_test"].unique()
    assert list(tested["known"]) == [2] and list(tested["unknown"]) == [6]  # a third of 6 grasps; all 6
    scores = pd.read_parquet(out / "tables" / "grasp_scores.parquet")
    assert len(scores) == results["n_test"].sum()
    judged = scores.groupby(["experiment", "classifier", "features", "node", "fold"])
    rates = judged.apply(lambda s: ((s["log_odds"] > 0) == s["stable"]).mean(), include_groups=False)
    merged = results.set_index(["experiment", "classifier", "features", "node", "fold"])["rate"]
    assert np.allclose(rates.sort_index(), merged.sort_index())  # the scores are the judgements rated
    summary = pd.read_parquet(out / "tables" / "grasp_summary.parquet")
    assert {"mean", "cylinder", "box"} == set(summary["node"])
    ceiling = pd.read_parquet(out / "tables" / "grasp_label_ceiling.parquet")
    assert sorted(ceiling["object"]) == ["box", "cylinder"] and ceiling["near_bound"].between(0.0, 1.0).all()
    for figure in ("grasp_rates", "grasp_roc", "grasp_llr"):
        assert (out / "figures" / f"{figure}.png").is_file()
    assert (out / "rerun" / "grasp_results.rrd").stat().st_size > 10_000
    report = (out / "report.md").read_text()
    assert "| known | mean | own |" in report and "TRO Table II" in report and "known > unknown (adaboost" in report
    assert "| true_pose |" in report


def test_the_samples_flow_draws_its_sizes_and_a_run_folder_is_tested_on_the_configs_objects(tmp_path):
    sim = configlib.to_dict(configlib.resolve(GraspSamplesConfig, overrides=[
        "objects=[box]", "strategies=[side]", "per_class=6", "shards=1", "folds=2", "sizes=[8,12]",
        "classifiers=[adaboost]"]))
    out = run_flow("grasp-exp-samples", sim, tmp_path / "run", show_progress=False)
    summary = pd.read_parquet(out / "tables" / "grasp_summary.parquet")
    assert sorted(summary.loc[summary["node"] == "box", "samples"]) == [8, 8, 12, 12]  # two feature sets
    assert (out / "figures" / "grasp_learning.png").is_file()
    with pytest.raises(InputError, match="field 'objects'.*no grasps of 'cone' were recorded \\(recorded: box\\)"):
        run_flow("grasp-exp-samples", {**sim, "objects": ["box", "cone"]}, tmp_path / "again", from_dir=out,
                 show_progress=False)
    with pytest.raises(InputError, match="field 'sizes'"):
        configlib.resolve(GraspSamplesConfig, overrides=["sizes=[50,300]"]).validate()
    with pytest.raises(InputError, match="field 'per_class'.*fewer than 2 of a class in a training fold"):
        configlib.resolve(GraspExpConfig, overrides=["per_class=3", "folds=2"]).validate()


def test_the_klr_flow_explores_seed_grasps_and_a_box_edge_and_labels_by_the_lift(tmp_path):
    config = configlib.to_dict(configlib.resolve(GraspKlrConfig, overrides=[
        "objects=[detergent,box]", "per_class=4", "edge_per_class=4", "shards=1", "folds=2", "max_attempts=60",
        "classifiers=[klr]"]))
    out = run_flow("grasp-exp-klr", config, tmp_path / "run", show_progress=False)
    grasps = pd.read_parquet(out / "tables" / "grasps.parquet")
    assert dict(grasps.groupby("object")["strategy"].first()) == {"box": "edge", "detergent": "explore"}
    assert (grasps["stable"] == grasps["level"].isin(["lifted", "transported", "rotated", "pushed"])).all()
    summary = pd.read_parquet(out / "tables" / "grasp_summary.parquet")
    assert set(summary["features"]) == {"tactile", "pose", "tactile+pose"}
    assert "IROS Table I" in (out / "report.md").read_text()
    with pytest.raises(InputError, match="seed grasps for detergent, coffee_pot only"):
        configlib.resolve(GraspKlrConfig, overrides=["objects=[cylinder]"]).validate()


def test_the_hmm_structure_is_both_numbers_or_neither():
    with pytest.raises(InputError, match="hmm_mix"):
        configlib.resolve(GraspExpConfig, overrides=["hmm_states=3"]).validate()


@pytest.mark.parametrize("experiment", ["known", "unknown", "all"])
def test_nested_hmm_selection_never_sees_the_test_fold(tmp_path, monkeypatch, experiment):
    from stages.grasp import experiments

    data = data_of(["cone", "bottle", "box"], per_object=8)
    monkeypatch.setattr(experiments, "load_grasps", lambda inputs, objects: data)
    seen, fitted = [], []

    def choose(train, topology, features, seed, per_class):
        seen.append(set(train.grasps["grasp"]))
        return 3, 2, []

    def fit(classifier, features, train, test, settings):
        fitted.append((set(train.grasps["grasp"]), set(test.grasps["grasp"]), settings))
        return {"rate": 1.0, "n_train": len(train.labels), "n_test": len(test.labels), "train_seconds": 0.0,
                "classify_ms": 0.0, "log_odds": np.zeros(len(test.labels))}

    monkeypatch.setattr(experiments, "choose_structure", choose)
    monkeypatch.setattr(experiments, "fit_and_score", fit)
    experiments.evaluate_grasps(tmp_path, {}, experiment=experiment, classifier="hmm_lr", features="tactile", folds=2,
                                seed=0, objects=["cone", "bottle", "box"], select_per_class=4)
    assert len(seen) == len(fitted) > 1
    for chosen_on, (train, test, settings) in zip(seen, fitted):
        assert chosen_on == train and not chosen_on & test  # chosen on its own training set only
        assert (settings["n_states"], settings["n_mix"]) == (3, 2)
    table = pd.read_parquet(tmp_path / "parts" / f"grasp_results-{experiment}-hmm_lr-tactile.parquet")
    assert set(table["hmm_states"]) == {3} and set(table["hmm_mix"]) == {2}



def test_a_training_set_of_one_class_is_a_one_line_error(tmp_path, monkeypatch):
    from stages.grasp import experiments

    data = data_of(["cone", "bottle"], per_object=4)
    data.grasps.loc[data.grasps["object"] == "cone", "stable"] = False  # no cone grasp held
    monkeypatch.setattr(experiments, "load_grasps", lambda inputs, objects: data)
    with pytest.raises(InputError, match="unknown test of 'bottle' would train on 'others', whose grasps are all of one"):
        experiments.evaluate_grasps(tmp_path, {}, experiment="unknown", classifier="adaboost", features="tactile",
                                    folds=2, seed=0, objects=["cone", "bottle"])
