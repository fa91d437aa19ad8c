"""Report sections: our results beside the paper's Table I."""

import pandas as pd

from pipeline.report import paper_comparison


def test_paper_comparison_sets_our_largest_size_beside_table_one():
    ours = pd.DataFrame({"experiment": ["exp3"] * 3, "pool_trials": [90, 900, 900], "train_trials": [81, 810, 810],
                         "predictor": ["multi_expert", "multi_expert", "static"],
                         "E_av": [0.2, 0.046, 0.052], "E_av_norm": [2.0, 0.84, 1.01], "E_f": [0.3, 0.095, 0.10],
                         "E_f_norm": [3.0, 0.89, 1.0], "E_av_norm_ci95": [0.5, 0.03, 0.01],
                         "E_f_norm_ci95": [0.6, 0.04, 0.02]})
    lines = paper_comparison(ours).splitlines()
    multi = next(line for line in lines if line.startswith("| multi_expert"))
    cells = [cell.strip() for cell in multi.strip("|").split("|")]
    # ours, our interval's half width, the paper's
    assert cells[:9] == ["multi_expert", "900", "810", "900", "0.046", "0.005", "0.84", "0.03", "0.014"]
    static = next(line for line in lines if line.startswith("| static"))
    assert "—" in static  # the paper has no static row
    assert not any(line.startswith("| multi_expert | 90 |") for line in lines)


def test_an_experiment_the_paper_did_not_report_says_so():
    ours = pd.DataFrame({"experiment": ["linked"], "pool_trials": [900], "train_trials": [810], "predictor": ["multi_expert"],
                         "E_av": [0.05], "E_av_norm": [0.9], "E_f": [0.1], "E_f_norm": [0.9]})
    assert "not in the paper's Table I" in paper_comparison(ours)
