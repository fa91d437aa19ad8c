import numpy as np
import pandas as pd
import pytest

from schemas.errors import InputError
from stages.grasp.evaluate import CLASSIFIERS, FEATURE_SETS, check_classifier, fit_and_score
from stages.grasp.features import FEATURES, POSE_COLUMNS, grasp_data
from synthetic_grasps import synthetic


@pytest.mark.parametrize("classifier, features", [(c, f) for c in CLASSIFIERS for f in FEATURE_SETS[c]])
def test_every_classifier_learns_a_separable_set_with_each_of_its_feature_sets(classifier, features):
    result = fit_and_score(classifier, features, synthetic(), synthetic(seed=1),
                           {"n_states": 2, "n_mix": 1} if classifier.startswith("hmm") else None)
    assert result["rate"] >= 0.8
    assert (result["n_train"], result["n_test"]) == (40, 40)
    assert result["train_seconds"] > 0 and result["classify_ms"] > 0


def test_an_unknown_classifier_or_feature_set_is_a_one_line_error():
    with pytest.raises(InputError, match="field 'classifiers'.*unknown classifier 'knn'"):
        check_classifier("knn", "tactile")
    with pytest.raises(InputError, match="field 'features'.*adaboost takes"):
        check_classifier("adaboost", "pose")


def test_klr_chooses_its_bandwidth_and_regulariser_by_cross_validation_unless_fixed():
    tuned, inputs = CLASSIFIERS["klr"]("tactile+pose", {})
    data = synthetic()
    tuned.fit(inputs(data), data.labels)
    assert set(tuned.best_params_) == {"sigma_t", "c"}
    pose_only, _ = CLASSIFIERS["klr"]("pose", {})
    assert set(pose_only.param_grid) == {"c"}  # no touch in the kernel, no touch bandwidth to choose
    fixed, _ = CLASSIFIERS["klr"]("tactile", {"sigma_t": 2.0, "c": 0.01})
    assert not hasattr(fixed, "param_grid")


def test_inner_folds_fit_small_training_sets_and_subsample_large_ones():
    from stages.grasp.folds import InnerFolds

    small = np.array([0, 0, 0, 1, 1, 1])
    assert InnerFolds(5).get_n_splits(y=small) == 3  # the rarer class has three members
    large = np.array([0] * 700 + [1] * 300)
    splits = list(InnerFolds(5, max_samples=200).split(np.zeros(1000), large))
    used = np.concatenate([test for _, test in splits])
    assert len(splits) == 5 and len(used) == len(set(used)) == 200  # each drawn sample tested once
    assert large[used].mean() == pytest.approx(0.3)  # stratified
