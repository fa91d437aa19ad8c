"""Small runs of the push paper's experiments for the `test_push_*` files, and readers of their tables.

Sizes are far below the paper's (tens of training pushes, a few test pushes), so the tests assert
only the properties that already hold clearly at this size.
"""

import pandas as pd

from pipeline import config as configlib
from pipeline.engine import run_flow
from pipeline.flows import FLOWS

# The h-step table (five pushes' predictions per push measured) only where a test reads it; the
# experts' bandwidth search on two held-out pushes, the fewest it runs on.
SMALL = ["test_trials=4", "batch_size=8", "n_points=30", "rerun_trials=1", "horizon_trials=0", "tuning_pushes=2"]
COMPARED = ["multi_expert", "regression"]  # what the claims compare; the single expert would only add time


def small_config(flow, *overrides):
    return configlib.to_dict(configlib.resolve(FLOWS[flow].config, overrides=[*SMALL, *overrides]))


def run_small(flow, tmp_path_factory, *overrides):
    return run_flow(flow, small_config(flow, *overrides), tmp_path_factory.mktemp(flow) / "run", show_progress=False)


def predictors_flag(*names):
    return "predictors=[" + ",".join(f'"{name}"' for name in names) + "]"


def summary(run):
    return pd.read_parquet(run / "tables" / "push_summary.parquet").set_index(["pool_trials", "predictor"])


def trials_tested(run):
    trials = pd.read_parquet(run / "tables" / "trials.parquet").set_index("trial")
    return trials.loc[sorted(pd.read_parquet(run / "tables" / "prediction_errors.parquet")["trial"].unique())]
