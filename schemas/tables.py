"""Arrow schemas of every table the pipeline writes, so that stages agree on columns, types and units.

Every field carries metadata ``{"unit": ..., "description": ...}``. Units are SI-like strings: ``"m"``,
``"rad"``, ``"s"``, ``"ms"`` (per-item timings), ``"deg"``, ``"Hz"``, ``"1"`` for dimensionless quantities and ``""`` for keys and labels.
Poses are in the world frame unless their description names another, as a position ``x, y, z`` and a unit quaternion ``qx, qy, qz, qw``
(scalar last, the convention of scipy and of the foxglove schemas).

A new table is one call to :func:`table`; it is then known to :data:`TABLES` and :func:`table_schema`.
"""

import pyarrow as pa

from schemas.errors import InputError

TABLES: dict[str, pa.Schema] = {}
"""Every declared table, by name."""

POSITION_SUFFIXES = ("x", "y", "z")
QUATERNION_SUFFIXES = ("qx", "qy", "qz", "qw")


def field(name: str, type_: pa.DataType, unit: str, description: str) -> pa.Field:
    """Declares one column, with the unit and description that readers of the file will see.

    Args:
        name: column name.
        type_: Arrow type of the column.
        unit: unit of the values: "m", "rad", "s", "ms", "deg", "Hz", "mm·steps" (a depth summed over
            steps), "1" (dimensionless) or "" (keys, labels).
        description: one line saying what the column holds.

    Returns:
        The Arrow field, with metadata ``{"unit": unit, "description": description}``.
    """
    return pa.field(name, type_, metadata={"unit": unit, "description": description})


def pose_columns(prefix: str) -> list[str]:
    """Names of the seven pose columns of ``prefix``, in file order, to select a pose out of a table.

    Args:
        prefix: the pose's name, e.g. ``"finger"``.

    Returns:
        ``[prefix_x, prefix_y, prefix_z, prefix_qx, prefix_qy, prefix_qz, prefix_qw]``.
    """
    return [f"{prefix}_{suffix}" for suffix in POSITION_SUFFIXES + QUATERNION_SUFFIXES]


def pose_fields(prefix: str, description: str, frame: str = "world") -> list[pa.Field]:
    """Declares a pose as seven float64 columns, so every pose is spelled the same way.

    Args:
        prefix: the pose's name, e.g. ``"finger"``; columns are ``prefix_x`` ... ``prefix_qw``.
        description: what the pose is, e.g. ``"fingertip pose"``.
        frame: the frame the pose is in.

    Returns:
        The position fields (unit "m") then the quaternion fields (xyzw, unit "1").
    """
    names = pose_columns(prefix)
    positions = [
        field(name, pa.float64(), "m", f"{description}: {axis} position in the {frame} frame")
        for name, axis in zip(names[:3], POSITION_SUFFIXES, strict=True)
    ]
    quaternion = [
        field(name, pa.float64(), "1", f"{description}: quaternion {part} (xyzw) in the {frame} frame")
        for name, part in zip(names[3:], QUATERNION_SUFFIXES, strict=True)
    ]
    return positions + quaternion


def table(name: str, description: str, fields: list[pa.Field]) -> pa.Schema:
    """Declares a table and registers it in :data:`TABLES`.

    Args:
        name: table name, as used by :func:`table_schema` and the Parquet helpers.
        description: one line saying what a row is.
        fields: the columns, in file order.

    Returns:
        The schema, with schema metadata ``{"table": name, "description": description}``.

    Raises:
        ValueError: the name is already declared, or two fields share a name, or a field has no unit.
    """
    if name in TABLES:
        raise ValueError(f"table '{name}' is declared twice")
    names = [f.name for f in fields]
    if len(set(names)) != len(names):
        raise ValueError(f"table '{name}' has duplicate columns")
    for f in fields:
        if f.metadata is None or b"unit" not in f.metadata:
            raise ValueError(f"table '{name}': column '{f.name}' has no unit")
    schema = pa.schema(fields, metadata={"table": name, "description": description})
    TABLES[name] = schema
    return schema


def table_schema(name: str) -> pa.Schema:
    """The schema of a declared table.

    Args:
        name: a key of :data:`TABLES`.

    Raises:
        InputError: no table of that name is declared.
    """
    try:
        return TABLES[name]
    except KeyError:
        raise InputError(f"unknown table; known tables: {', '.join(sorted(TABLES))}", field=name) from None


PUSH_STEPS = table(
    "push_steps",
    "One row per simulation step of a push trial: finger pose, observed and true object pose, contact.",
    [
        field("trial", pa.int32(), "", "trial id, key into the trials table"),
        field("step", pa.int32(), "", "step index within the trial, from 0"),
        field("time", pa.float64(), "s", "time since the start of the trial"),
        *pose_fields("finger", "fingertip pose"),
        *pose_fields("object", "observed object pose, with tracker-like noise"),
        *pose_fields("true_object", "ground-truth object pose"),
        field("contact", pa.bool_(), "", "whether the finger touches the object at this step"),
    ],
)

TRIALS = table(
    "trials",
    "One row per push trial: what was pushed, how, and what the object did.",
    [
        field("trial", pa.int32(), "", "trial id"),
        field("batch", pa.int32(), "", "batch of trials the trial was generated in"),
        field("dataset", pa.string(), "", "which data set of the run the trial belongs to (training, test, ...)"),
        field("object", pa.string(), "", "name of the pushed object"),
        field("family", pa.string(), "", "push family the push was drawn from"),
        field("seed", pa.int64(), "", "random seed the trial was generated from"),
        field("push_start_x", pa.float64(), "m", "finger start position, x, world frame"),
        field("push_start_y", pa.float64(), "m", "finger start position, y, world frame"),
        field("push_start_z", pa.float64(), "m", "finger start position, z, world frame"),
        field("push_end_x", pa.float64(), "m", "finger end position, x, world frame"),
        field("push_end_y", pa.float64(), "m", "finger end position, y, world frame"),
        field("push_end_z", pa.float64(), "m", "finger end position, z, world frame"),
        field("n_steps", pa.int32(), "1", "number of steps recorded in the trial"),
        field("travel", pa.float64(), "m", "distance moved by the object centre, start to end"),
        field("max_rotation", pa.float64(), "deg", "largest rotation angle of the object relative to its start pose"),
        field("max_tilt", pa.float64(), "deg", "largest angle of the object's up axis from its initial direction"),
        field("toppled", pa.bool_(), "", "whether the object fell over"),
        field("moved", pa.bool_(), "", "whether the object moved at all"),
    ],
)

_ERROR_FIELDS = [
    field("E_av", pa.float64(), "m", "point error (Eq. 13) averaged over the steps of a push (Eq. 15)"),
    field("E_av_norm", pa.float64(), "1", "step-averaged point error over the average range R_t (Eq. 15)"),
    field("E_f", pa.float64(), "m", "point error at the final step (Eq. 16)"),
    field("E_f_norm", pa.float64(), "1", "final-step point error over the final range R_T (Eq. 16)"),
]
_VIOLATIONS = [
    field("violations", pa.int64(), "1",
          "predicted steps that break impenetrability: finger inside the object or object below the table"),
    field("finger_violations", pa.int64(), "1", "predicted steps with the finger inside the object"),
    field("ground_violations", pa.int64(), "1", "predicted steps with the object below the table"),
]


def _penetrations(over: str) -> list[pa.Field]:
    """The penetration depths of a push's predicted steps, summed over them, `over` what."""
    return [field("finger_penetration", pa.float64(), "mm·steps",
                  f"depth of the finger tip inside the predicted object, summed over the push's steps{over}"),
            field("ground_penetration", pa.float64(), "mm·steps",
                  f"depth of the predicted object's lowest point below the table, summed over the push's steps{over}")]


_TRAINING_SIZES = [
    field("pool_trials", pa.int32(), "1", "trials of the training data set taken (the paper's 9/90/900)"),
    field("train_trials", pa.int32(), "1",
          "trials each model learned from: the pool less the largest test fold (k-fold CV), the pool (transfer)"),
]

PREDICTION_ERRORS = table(
    "prediction_errors",
    "One row per test trial of a predictor in a cross-validation fold of an experiment.",
    [
        field("experiment", pa.string(), "", "experiment name"),
        *_TRAINING_SIZES,
        field("predictor", pa.string(), "", "predictor name"),
        field("fold", pa.int32(), "", "cross-validation fold"),
        field("trial", pa.int32(), "", "test trial id"),
        *_ERROR_FIELDS,
        *_VIOLATIONS,
        *_penetrations(""),
    ],
)

PUSH_RESULTS = table(
    "push_results",
    "One row per experiment, training-set size, predictor and fold: errors averaged over the fold's test trials.",
    [
        field("experiment", pa.string(), "", "experiment name"),
        *_TRAINING_SIZES,
        field("predictor", pa.string(), "", "predictor name"),
        field("fold", pa.int32(), "", "cross-validation fold"),
        field("n_test", pa.int32(), "1", "test trials in the fold"),
        *_ERROR_FIELDS,
        *_VIOLATIONS,
        *_penetrations(", mean over the test pushes"),
    ],
)

PUSH_SUMMARY = table(
    "push_summary",
    "The paper's Table I layout: one row per experiment, training-set size and predictor, over all folds.",
    [
        field("experiment", pa.string(), "", "experiment name"),
        *_TRAINING_SIZES,
        field("predictor", pa.string(), "", "predictor name"),
        field("folds", pa.int32(), "1", "cross-validation folds"),
        field("n_test", pa.int32(), "1", "test trials over all folds"),
        *_ERROR_FIELDS,
        field("E_av_std", pa.float64(), "m", "standard deviation over test trials of E_av"),
        field("E_av_norm_std", pa.float64(), "1", "standard deviation over test trials of E_av_norm"),
        field("E_av_norm_ci95", pa.float64(), "1",
              "half width of the 95 % Student-t interval of E_av_norm: over fold means (cross-validation) or test "
              "pushes (transfer)"),
        field("E_f_norm_ci95", pa.float64(), "1", "the same for E_f_norm"),
        *_VIOLATIONS,
        *_penetrations(", mean over the test pushes"),
    ],
)

_TRACK_KEYS = [
    field("experiment", pa.string(), "", "experiment name"),
    field("scenario", pa.string(), "", "recorded scenario: accuracy, occlusion, blur, occlusion_blur, or replay"),
    field("motion_model", pa.string(), "", "tracker: static, learned, learned_sampling or pure_prediction"),
]

TRACK_POSES = table(
    "track_poses",
    "One row per replayed episode, camera frame and tracker: the tracked object pose.",
    [
        field("scenario", pa.string(), "", "recorded scenario the episode belongs to"),
        field("episode", pa.int32(), "", "episode (trial) id in its recording"),
        field("frame", pa.int32(), "", "camera frame index within the episode"),
        field("time", pa.float64(), "s", "time since the episode's first frame"),
        field("tracker", pa.string(), "", "tracker (motion model) name"),
        *pose_fields("pose", "tracked object pose"),
        field("confidence", pa.float64(), "1", "the particles' mean match c (Eq. 10), 0 for pure prediction"),
        field("visual", pa.bool_(), "", "whether the image corrected the frame (c above the threshold c_th)"),
        field("error", pa.float64(), "m", "E_t (Eq. 14) at frames with a recorded true pose, else null"),
    ],
)

_TRACK_ERRORS = [
    field("E_mean", pa.float64(), "m", "mean over recorded steps of E_t, the surface points' displacement (Eq. 14)"),
    field("E_max", pa.float64(), "m", "largest E_t"),
    field("lost_fraction", pa.float64(), "1", "share of recorded steps with E_t above the lost bound"),
    field("fps", pa.float64(), "Hz", "frames tracked per second of computing (decoding excluded)"),
    field("visual_fraction", pa.float64(), "1", "share of frames whose image was used (c above c_th); the "
          "others were predicted by the motion model alone (Eq. 11)"),
    field("blind_seconds", pa.float64(), "s", "the longest stretch of consecutive frames without the image: "
          "how long the tracker went by its motion model alone before it re-acquired the object"),
]

TRACK_RESULTS = table(
    "track_results",
    "One row per experiment, scenario, tracker and episode.",
    [*_TRACK_KEYS, field("episode", pa.int32(), "", "episode (trial) id"),
     field("frames", pa.int32(), "1", "camera frames tracked"), *_TRACK_ERRORS],
)

TRACK_SUMMARY = table(
    "track_summary",
    "One row per experiment, scenario and tracker, over its episodes.",
    [*_TRACK_KEYS, field("episodes", pa.int32(), "1", "episodes tracked"), *_TRACK_ERRORS,
     field("E_mean_std", pa.float64(), "m", "standard deviation over episodes of E_mean"),
     field("E_mean_kept", pa.float64(), "m", "E_mean over the episodes the static tracker never lost (the "
           "paper's selection for its accuracy comparison); null when it lost all or did not run"),
     field("episodes_kept", pa.int32(), "1", "episodes the static tracker never lost")],
)

_BOOTSTRAP_KEYS = [
    field("round", pa.int32(), "", "learning round: 0 before any model was learned from tracks, r ≥ 1 "
          "tracks with the model learned from round r − 1's tracks"),
    field("scenario", pa.string(), "", "scenario tracked, or `film` for the pushes the models learn from"),
    field("motion_model", pa.string(), "", "static; bootstrapped (the model learned from tracks); or "
          "ground_truth (for reference: the same learner on the film's true poses)"),
]

BOOTSTRAP_EPISODES = table(
    "bootstrap_episodes",
    "One row per track-bootstrap round, scenario, motion model and episode.",
    [*_BOOTSTRAP_KEYS, field("episode", pa.int32(), "", "episode (trial) id"),
     field("E_mean", pa.float64(), "m", "mean E_t over the episode's recorded steps (Eq. 14)"),
     field("lost_fraction", pa.float64(), "1", "share of recorded steps with E_t above the lost bound")],
)

BOOTSTRAP_RESULTS = table(
    "bootstrap_results",
    "One row per track-bootstrap round, scenario and motion model, over its episodes.",
    [*_BOOTSTRAP_KEYS, field("episodes", pa.int32(), "1", "episodes tracked"),
     field("E_mean", pa.float64(), "m", "mean over episodes of E_mean"),
     field("E_mean_std", pa.float64(), "m", "standard deviation over episodes of E_mean"),
     field("lost_fraction", pa.float64(), "1", "mean over episodes of the lost fraction"),
     field("predictor_E_av_norm", pa.float64(), "1", "the motion model's open-loop E_av^norm against the truth "
           "on the test scenario's pushes, from their planned finger paths; null for static"),
     field("vs_static", pa.float64(), "m", "mean paired difference of E_mean to the static tracker, same episodes"),
     field("vs_static_low", pa.float64(), "m", "its 95 % interval, low end"),
     field("vs_static_high", pa.float64(), "m", "its 95 % interval, high end"),
     field("vs_static_p", pa.float64(), "1", "Wilcoxon signed-rank p-value of the paired difference")],
)

_PADS = ("finger1_proximal", "finger1_distal", "finger2_proximal", "finger2_distal", "finger3_proximal",
         "finger3_distal")
_MOMENTS = ("m00", "m10", "m01", "m20", "m11", "m02")
_JOINTS = ("rotation", "finger1_proximal", "finger1_distal", "finger2_proximal", "finger2_distal",
           "finger3_proximal", "finger3_distal")

GRASP_SEQUENCES = table(
    "grasp_sequences",
    "One row per sample of a grasp, from the first contact to the static state: the pads' image moments "
    "(Eq. 5) and the joints.",
    [
        field("grasp", pa.string(), "", "grasp id, key into the grasps table"),
        field("sample", pa.int32(), "", "sample index within the grasp, from 0"),
        field("t", pa.float64(), "s", "time since the first contact"),
        *[field(f"{pad}_{moment}", pa.float64(), "1",
                f"moment {moment} of the {pad.replace('_', ' ')} pad's image (texel indices, 12-bit counts)")
          for pad in _PADS for moment in _MOMENTS],
        *[field(f"joint_{joint}", pa.float64(), "rad", f"the {joint.replace('_', ' ')} joint's angle")
          for joint in _JOINTS],
    ],
)

GRASPS = table(
    "grasps",
    "One row per recorded grasp: what was grasped and how, where the hand ended up, and its labels.",
    [
        field("grasp", pa.string(), "", "grasp id"),
        field("object", pa.string(), "", "object name"),
        field("scale", pa.float64(), "1", "object scale (1: nominal size)"),
        field("placement", pa.string(), "", "how the object rested: standing or lying"),
        field("strategy", pa.string(), "", "grasp strategy: spherical, side, top or box"),
        field("preshape", pa.string(), "", "preshape: parallel (7th joint 0°), ball (60°) or opposed (90°)"),
        field("preshape_rotation", pa.float64(), "rad", "7th joint of the preshape"),
        field("preshape_proximal", pa.float64(), "rad", "proximal joints of the preshape"),
        field("preshape_distal", pa.float64(), "rad", "distal joints of the preshape"),
        *pose_fields("pose", "gripper (palm) pose at the static state", frame="object"),
        *pose_fields("hand", "palm pose in the world at the static state"),
        *pose_fields("object_pose", "object pose in the world at the static state"),
        field("approach_x", pa.float64(), "1", "approach direction, x, world frame"),
        field("approach_y", pa.float64(), "1", "approach direction, y, world frame"),
        field("approach_z", pa.float64(), "1", "approach direction, z, world frame"),
        field("approach_angle", pa.float64(), "rad", "angle between the approach direction and gravity"),
        field("standoff", pa.float64(), "m", "distance backed off after the hand first touched"),
        field("samples", pa.int32(), "1", "samples in the grasp's sequence"),
        field("level", pa.string(), "", "last stage of the physical test passed: none, reached, lifted, "
              "transported, rotated or pushed"),
        field("stable", pa.bool_(), "", "at least rotated without the object moving in the hand"),
        field("slip_translation", pa.float64(), "m", "largest motion of the object in the hand while held"),
        field("slip_rotation", pa.float64(), "deg", "largest rotation of the object in the hand while held"),
        field("epsilon_force", pa.float64(), "1", "largest ball in the grasp wrench space, forces (per N of grip)"),
        field("epsilon_torque", pa.float64(), "m", "largest ball in the grasp wrench space, torques (per N)"),
        field("epsilon_cmc", pa.float64(), "m", "distance of the contacts' centroid to the centre of mass"),
        field("stable_analytic", pa.bool_(), "", "the TRO paper's label for simulated grasps: all three ε within "
              "the analytic thresholds set beforehand (ε_force > 0.1, ε_torque > 0, ε_cmc ≤ 3 cm)"),
        field("pressed_texels", pa.float64(), "1", "at the static state, mean over the pads touched of texels above "
              "3 σ of the noise"),
        field("saturated_fraction", pa.float64(), "1", "at the static state, the fraction of those texels at "
              "saturation"),
    ],
)

GRASP_COUNTS = table(
    "grasp_counts",
    "One row per object and strategy of a grasp run: attempts, recorded grasps by class and by level.",
    [
        field("object", pa.string(), "", "object name"),
        field("strategy", pa.string(), "", "grasp strategy"),
        field("attempts", pa.int64(), "1", "grasps tried"),
        field("misses", pa.int64(), "1", "tries not recorded: the hand would start in the table, or its fingers "
              "never touched the object"),
        field("grasps", pa.int64(), "1", "grasps recorded"),
        field("stable", pa.int64(), "1", "recorded grasps labelled stable"),
        field("unstable", pa.int64(), "1", "recorded grasps labelled unstable"),
        *[field(level, pa.int64(), "1", f"recorded grasps whose last stage passed was '{level}'")
          for level in ("none", "reached", "lifted", "transported", "rotated", "pushed")],
        field("stable_analytic", pa.int64(), "1", "recorded grasps the analytic thresholds call stable"),
        field("labels_agree", pa.float64(), "1", "fraction of recorded grasps whose analytic label is the physical one"),
        field("pressed_texels", pa.float64(), "1", "mean over the grasps of their pressed texels per pad touched"),
        field("saturated_fraction", pa.float64(), "1", "mean over the grasps of their fraction of pressed texels "
              "saturated"),
    ],
)

GRASP_RESULTS = table(
    "grasp_results",
    "One row per grasp experiment, node (object), classifier, feature set and fold: the rate of correct "
    "stability classification.",
    [
        field("experiment", pa.string(), "", "known, unknown, all, samples, primitive or hierarchy (see "
              "stages.grasp.splits)"),
        field("node", pa.string(), "", "what is tested: an object, object/strategy, 'all' or 'root'"),
        field("trained_on", pa.string(), "", "what the classifier learnt from: 'own' (the node), 'others' (every "
              "other object) or a node"),
        field("samples", pa.int32(), "1", "grasps the node's tests draw from (the samples experiment's size)"),
        field("classifier", pa.string(), "", "adaboost, svm, hmm_lr, hmm_ergodic or klr"),
        field("features", pa.string(), "", "tactile, tactile+joints, pose or tactile+pose"),
        field("fold", pa.int32(), "", "fold index (0 when train and test sets are separate by design)"),
        field("rate", pa.float64(), "1", "share of test grasps classified correctly"),
        field("n_train", pa.int32(), "1", "training grasps"),
        field("n_test", pa.int32(), "1", "test grasps"),
        field("train_seconds", pa.float64(), "s", "time to fit the classifier"),
        field("classify_ms", pa.float64(), "ms", "time to judge one grasp"),
        field("hmm_states", pa.int32(), "1", "the HMM pair's states (0: not an HMM)"),
        field("hmm_mix", pa.int32(), "1", "the HMM pair's mixture components per state (0: not an HMM)"),
    ],
)

GRASP_SUMMARY = table(
    "grasp_summary",
    "One row per grasp experiment, node, classifier and feature set: the rate over folds.",
    [
        field("experiment", pa.string(), "", "as in grasp_results"),
        field("node", pa.string(), "", "as in grasp_results, or 'mean' over the nodes (the hierarchy: "
              "'level2_mean', 'level3_mean')"),
        field("trained_on", pa.string(), "", "as in grasp_results"),
        field("samples", pa.int32(), "1", "as in grasp_results (for a mean: 0 unless the nodes share it)"),
        field("classifier", pa.string(), "", "classifier name"),
        field("features", pa.string(), "", "feature set"),
        field("folds", pa.int32(), "1", "folds averaged (for node 'mean': objects averaged)"),
        field("rate", pa.float64(), "1", "mean share of test grasps classified correctly"),
        field("rate_std", pa.float64(), "1", "standard deviation over folds"),
    ],
)

GRASP_SCORES = table(
    "grasp_scores",
    "One row per test grasp of every grasp experiment's test: how strongly the classifier judged it stable.",
    [
        field("experiment", pa.string(), "", "as in grasp_results"),
        field("node", pa.string(), "", "as in grasp_results"),
        field("trained_on", pa.string(), "", "as in grasp_results"),
        field("samples", pa.int32(), "1", "as in grasp_results"),
        field("classifier", pa.string(), "", "classifier name"),
        field("features", pa.string(), "", "feature set"),
        field("fold", pa.int32(), "", "as in grasp_results"),
        field("grasp", pa.string(), "", "grasp id, as in the grasps table"),
        field("stable", pa.bool_(), "", "the physical test's label"),
        field("log_odds", pa.float64(), "1", "log P(stable)/P(unstable) (HMM pairs: the log-likelihood ratio less "
              "the threshold); positive: judged stable"),
    ],
)

ICRA_THRESHOLDS = table(
    "icra_thresholds",
    "The ICRA paper's Table III: left-to-right HMM pairs on the planner's executed grasps, judged with a margin "
    "on the log-likelihood ratio; one row per protocol, threshold and structure tried.",
    [
        field("protocol", pa.string(), "", "cross_validation (10-fold) or no_cross_validation (one 75 / 25 split)"),
        field("threshold", pa.string(), "", "th1, th2 or th3: the margin at the 25th, 50th or 75th percentile of the "
              "training grasps' |log-likelihood ratio|; th0: no margin (maximum likelihood)"),
        field("n_states", pa.int64(), "1", "states of each HMM"),
        field("n_mix", pa.int64(), "1", "mixture components per state"),
        field("rate", pa.float64(), "1", "share of test grasps recognised as their class (mean over the folds)"),
        field("folds", pa.int64(), "1", "test splits"),
        field("chosen", pa.bool_(), "", "the best rate of its protocol and threshold (chosen on the test data, as the "
              "paper did)"),
    ],
)

GRASP_LABEL_CEILING = table(
    "grasp_label_ceiling",
    "One row per object of a grasp experiment: how much of the stability label the grasp's final state "
    "decides (stages.grasp.label_ceiling).",
    [
        field("object", pa.string(), "", "object name"),
        field("grasps", pa.int32(), "1", "the object's grasps"),
        field("near_bound", pa.float64(), "1", "share of grasps whose largest slip in the test lies within a "
              "factor 1.5 of its bound (1 cm, 10°)"),
        field("touch", pa.float64(), "1", "cross-validated AdaBoost rate from the moments and joints at the "
              "static state"),
        field("true_pose", pa.float64(), "1", "the same from the hand's exact pose in the object frame and the "
              "object's scale, which the hand does not sense"),
        field("both", pa.float64(), "1", "the same from touch and true pose together: what the final state can "
              "tell"),
    ],
)

PLANNED_GRASPS = table(
    "planned_grasps",
    "One row per execution of a planned grasp hypothesis: the planner's analytic verdict beside the executed "
    "level (stages.grasp.planned; ICRA Tables I and II).",
    [
        field("object", pa.string(), "", "object name or mesh file"),
        field("hypothesis", pa.string(), "", "b<box><face>@<offset mm>/<roll deg>, unique per object"),
        field("box", pa.int32(), "", "index of the decomposition's box the hand approaches"),
        field("face", pa.string(), "", "the box face approached (+x … -z, in the box's frame)"),
        field("offset", pa.float64(), "m", "Δ: the palm backed off along the approach after the first touch"),
        field("approach_x", pa.float64(), "1", "planned approach direction, world frame"),
        field("approach_y", pa.float64(), "1", "planned approach direction, world frame"),
        field("approach_z", pa.float64(), "1", "planned approach direction, world frame"),
        field("analytic_epsilon_force", pa.float64(), "1", "ε_f of the nominal, noiseless grasp"),
        field("analytic_epsilon_torque", pa.float64(), "1", "ε_τ of the nominal grasp (N·m per N)"),
        field("analytic_epsilon_cmc", pa.float64(), "m", "contacts' centroid to the centre of mass (NaN: no contact)"),
        field("analytic_stable", pa.bool_(), "", "the planner's verdict: ε above the thresholds"),
        field("analytic_level", pa.string(), "", "the level the nominal grasp reaches in the physical test"),
        field("repeat", pa.int32(), "", "which execution of the hypothesis"),
        field("grasp", pa.string(), "", "the recorded grasp's id (as in the grasps table); empty: no contact"),
        field("level", pa.string(), "", "the executed grasp's level: none, reached, lifted, transported, rotated, "
              "pushed"),
        field("stable", pa.bool_(), "", "the executed grasp's label"),
    ],
)

CLOSED_LOOP_RESULTS = table(
    "closed_loop_results",
    "One row per attempt sequence of the grasp-closed-loop flow: a policy's trial on a held-out object "
    "(stages.grasp.closed_loop).",
    [
        field("policy", pa.string(), "", "open_loop, assess_hmm, assess_oneshot or assess_klr"),
        field("object", pa.string(), "", "the held-out object (name or mesh file)"),
        field("trial", pa.int32(), "", "which placement of the object; every policy meets the same ones"),
        field("attempts", pa.int32(), "1", "grasps tried, touching or not"),
        field("success", pa.bool_(), "", "lifted, and the grasp held through the physical test"),
        field("dropped", pa.bool_(), "", "lifted, and the grasp failed the physical test"),
        field("outcome", pa.string(), "", "success, dropped, gave_up (the attempt limit) or no_grasp (no hypothesis)"),
        field("tried", pa.string(), "", "the hypotheses tried, in order, space-separated"),
        field("seconds_per_attempt", pa.float64(), "s", "wall time per attempt, simulation included"),
    ],
)

def _level_counts() -> list[pa.Field]:
    """Executions counted by the last stage of the physical test they held."""
    held = {"none": "whose hand never touched the object", "reached": "that reached the grasp and failed the lift",
            "lifted": "that held the lift and failed the transport", "transported": "that held the transport and "
            "failed the turn", "rotated": "that held the turn and failed the push", "pushed": "that held the push: "
            "the whole test"}
    return [field(level, pa.int32(), "1", f"executions {what}") for level, what in held.items()]


PLANNED_LEVELS = table(
    "planned_levels",
    "ICRA Table I: per held-out object and analytic label, how the planner's executed grasps ended.",
    [
        field("object", pa.string(), "", "object name or mesh file"),
        field("analytic", pa.string(), "", "s: analytically stable, u: unstable"),
        field("planned", pa.int32(), "1", "planned grasps, the offsets Δ not counted"),
        field("with_offsets", pa.int32(), "1", "hypotheses with each offset Δ"),
        *_level_counts(),
        field("stable", pa.int32(), "1", "executions labelled stable"),
        field("unstable", pa.int32(), "1", "executions labelled unstable"),
        field("nominal_stable", pa.int32(), "1",
              "executions of hypotheses whose nominal, noiseless grasp was stable: where they fail, the "
              "uncertainty did it; where the rest fail, the dynamics the analytic measure ignores"),
    ],
)

REPEATED_LEVELS = table(
    "repeated_levels",
    "ICRA Table II: a few planned grasps, each executed many times: the spread of their levels.",
    [
        field("object", pa.string(), "", "object name or mesh file"),
        field("hypothesis", pa.string(), "", "as in planned_grasps"),
        field("analytic", pa.string(), "", "S: analytically stable, U: unstable"),
        field("analytic_level", pa.string(), "", "the level of the nominal, noiseless grasp"),
        field("executions", pa.int32(), "1", "times executed"),
        *_level_counts(),
    ],
)

CLOSED_LOOP_SUMMARY = table(
    "closed_loop_summary",
    "Per held-out object (and 'all') and policy: the closed-loop trials' rates and costs.",
    [
        field("object", pa.string(), "", "object name, or 'all' over the held-out objects"),
        field("policy", pa.string(), "", "open_loop, assess_hmm, assess_oneshot or assess_klr"),
        field("trials", pa.int32(), "1", "attempt sequences"),
        field("success", pa.float64(), "1", "share of trials that lifted a grasp that held"),
        field("dropped", pa.float64(), "1", "share of trials that lifted a grasp that failed"),
        field("gave_up", pa.float64(), "1", "share of trials that reached the attempt limit without lifting"),
        field("attempts", pa.float64(), "1", "mean grasps per trial"),
        field("regrasps_per_success", pa.float64(), "1", "re-grasps (attempts beyond the first) per success"),
        field("seconds_per_attempt", pa.float64(), "s", "wall time per attempt, simulation included"),
        field("drops_avoided", pa.int32(), "1", "trials open loop dropped and this policy did not (paired)"),
        field("drops_added", pa.int32(), "1", "trials this policy dropped and open loop did not (paired)"),
        field("drop_p_value", pa.float64(), "1",
              "one-sided sign test on the paired trials that this policy drops less often than open loop"),
    ],
)


TOUCH_GRASPS = table(
    "touch_grasps",
    "One row per imported real grasp with electrode tactile sensors (BTS3): its label and the snapshot of "
    "every electrode after closing (stages.grasp.extract_touch).",
    [
        field("grasp", pa.string(), "", "grasp id: data set, orientation and row"),
        field("object", pa.string(), "", "object name, as the data set names it"),
        field("orientation", pa.string(), "", "the hand's orientation: palm_down or palm_side"),
        field("stable", pa.bool_(), "", "the object did not slip"),
        field("row", pa.int32(), "", "the grasp's row in its source file (1: first data row)"),
        *[field(f"{sensor}_{k}", pa.float64(), "1", f"electrode {k} of the {name} sensor, raw value")
          for sensor, name in (("ff", "index finger's"), ("mf", "middle finger's"), ("th", "thumb's"))
          for k in range(1, 25)],
    ],
)

TOUCH_COUNTS = table(
    "touch_counts",
    "Per orientation of the imported real grasps (and 'all'): how many, how many stable, of how many objects.",
    [
        field("orientation", pa.string(), "", "palm_down, palm_side or all"),
        field("grasps", pa.int32(), "1", "grasps"),
        field("stable", pa.int32(), "1", "grasps whose object did not slip"),
        field("slipped", pa.int32(), "1", "grasps whose object slipped"),
        field("objects", pa.int32(), "1", "distinct objects"),
    ],
)

TOUCH_RESULTS = table(
    "touch_results",
    "One row per fold of a stability classifier on imported real grasps (stages.grasp.evaluate_touch).",
    [
        field("protocol", pa.string(), "", "stratified (10-fold by label) or objects (whole objects held out)"),
        field("orientation", pa.string(), "", "palm_down, palm_side or both"),
        field("classifier", pa.string(), "", "adaboost, svm, svm_grid or klr"),
        field("features", pa.string(), "", "electrodes (the 72 raw values) or summary (per sensor mean, std, "
              "min, max)"),
        field("fold", pa.int32(), "", "fold index"),
        field("rate", pa.float64(), "1", "share of the fold's test grasps classified correctly"),
        field("n_train", pa.int32(), "1", "training grasps"),
        field("n_test", pa.int32(), "1", "test grasps"),
        field("train_seconds", pa.float64(), "s", "time to fit the classifier (its inner search included)"),
        field("classify_ms", pa.float64(), "ms", "time to judge one grasp"),
    ],
)

TOUCH_SUMMARY = table(
    "touch_summary",
    "Per protocol, orientation, classifier and features: the folds' mean rate on imported real grasps.",
    [
        field("protocol", pa.string(), "", "stratified or objects"),
        field("orientation", pa.string(), "", "palm_down, palm_side or both"),
        field("classifier", pa.string(), "", "adaboost, svm, svm_grid or klr"),
        field("features", pa.string(), "", "electrodes or summary"),
        field("folds", pa.int32(), "1", "folds"),
        field("rate", pa.float64(), "1", "mean share of test grasps classified correctly"),
        field("rate_sd", pa.float64(), "1", "standard deviation of the rate over the folds"),
    ],
)

REAL_PUBLISHED = table(
    "real_published",
    "Published figures on the real data sets, to set beside ours (datasets/reference/real_published.csv).",
    [
        field("protocol", pa.string(), "", "how the figure was measured (stratified, one-step, …)"),
        field("orientation", pa.string(), "", "which part of the data set (both, abs, …)"),
        field("model", pa.string(), "", "the published model"),
        field("metric", pa.string(), "", "accuracy or nmse"),
        field("value", pa.float64(), "1", "the published figure"),
        field("source", pa.string(), "", "where it was published"),
    ],
)

ONE_STEP_CHANGES = table(
    "one_step_changes",
    "One row per test step of a predictor: the object's planar change over the step, true and predicted from "
    "the true pose at its start, in the object's frame then (stages.push.one_step).",
    [
        field("experiment", pa.string(), "", "experiment name"),
        *_TRAINING_SIZES,
        field("predictor", pa.string(), "", "predictor name"),
        field("fold", pa.int32(), "", "cross-validation fold"),
        field("trial", pa.int32(), "", "test trial id"),
        field("step", pa.int32(), "", "the step's start, from 0"),
        field("true_dx", pa.float64(), "m", "true change along the object's x"),
        field("true_dy", pa.float64(), "m", "true change along the object's y"),
        field("true_dyaw", pa.float64(), "rad", "true change of yaw"),
        field("pred_dx", pa.float64(), "m", "predicted change along the object's x"),
        field("pred_dy", pa.float64(), "m", "predicted change along the object's y"),
        field("pred_dyaw", pa.float64(), "rad", "predicted change of yaw"),
    ],
)

ONE_STEP_NMSE = table(
    "one_step_nmse",
    "Per experiment, training size and predictor: the normalised mean squared error of the one-step planar "
    "pose change (Bauza and Rodriguez 2017's metric).",
    [
        field("experiment", pa.string(), "", "experiment name"),
        *_TRAINING_SIZES,
        field("predictor", pa.string(), "", "predictor name"),
        field("nmse", pa.float64(), "1", "mean of the three components' NMSE (1: no better than the mean change)"),
        field("nmse_dx", pa.float64(), "1", "MSE of dx over the variance of the true dx"),
        field("nmse_dy", pa.float64(), "1", "MSE of dy over the variance of the true dy"),
        field("nmse_dyaw", pa.float64(), "1", "MSE of dyaw over the variance of the true dyaw"),
        field("steps", pa.int32(), "1", "test steps"),
    ],
)

HORIZON_ERRORS = table(
    "horizon_errors",
    "One row per test push and horizon h of a predictor: its h-step predictions restarted from the true pose "
    "at regular steps (stages.push.horizons), summed.",
    [
        field("experiment", pa.string(), "", "experiment name"),
        *_TRAINING_SIZES,
        field("predictor", pa.string(), "", "predictor name"),
        field("fold", pa.int32(), "", "cross-validation fold"),
        field("trial", pa.int32(), "", "test trial id"),
        field("horizon", pa.int32(), "1", "steps predicted from each restart"),
        field("E_sum", pa.float64(), "m", "point error h steps after each restart (Eq. 13), summed over restarts"),
        field("R_sum", pa.float64(), "m", "the true displacement over those h steps (standing still's error), summed"),
        field("starts", pa.int32(), "1", "restarts of the push that reach h steps"),
    ],
)

PUSH_HORIZONS = table(
    "push_horizons",
    "Per experiment, training size, predictor and horizon h: the error of h-step predictions restarted from "
    "the true pose, which tells a poor one-step model from open-loop drift.",
    [
        field("experiment", pa.string(), "", "experiment name"),
        *_TRAINING_SIZES,
        field("predictor", pa.string(), "", "predictor name"),
        field("horizon", pa.int32(), "1", "steps predicted from each restart"),
        field("E", pa.float64(), "m", "mean point error h steps after a restart"),
        field("E_norm", pa.float64(), "1", "summed error over the summed true displacement (1: no better than static)"),
        field("starts", pa.int32(), "1", "restarts measured"),
        field("pushes", pa.int32(), "1", "test pushes measured"),
    ],
)

PUSH_ABLATION = table(
    "push_ablation",
    "push-ablation: per experiment and variant of the product of experts, its errors over the test pushes and "
    "its paired difference to the full model on the same pushes.",
    [
        field("experiment", pa.string(), "", "experiment name"),
        field("variant", pa.string(), "", "which experts take part, or which addition is switched off"),
        field("predictor", pa.string(), "", "the predictor the variant changes"),
        *_TRAINING_SIZES,
        field("E_av_norm", pa.float64(), "1", "mean normalised average error over the test pushes (Eq. 16)"),
        field("E_f_norm", pa.float64(), "1", "mean normalised final error over the test pushes"),
        field("finger_penetration", pa.float64(), "mm·steps", "mean depth of the finger in the object, summed over a push"),
        field("ground_penetration", pa.float64(), "mm·steps", "mean depth of the object in the table, summed over a push"),
        field("E_av_norm_ci95", pa.float64(), "1", "half width of the 95 % Student-t interval of E_av_norm's mean over pushes"),
        field("n_test", pa.int32(), "1", "test pushes"),
        field("vs_full", pa.float64(), "1", "mean of E_av_norm minus the full model's, push by push"),
        field("vs_full_low", pa.float64(), "1", "lower end of that difference's 95 % interval"),
        field("vs_full_high", pa.float64(), "1", "upper end of that difference's 95 % interval"),
        field("vs_full_p", pa.float64(), "1", "two-sided Wilcoxon signed-rank p-value of that difference"),
    ],
)

_VISIT_KEYS = [
    field("object", pa.string(), "", "the object pushed (the truth, which the learner is not told)"),
    field("trial", pa.int32(), "", "trial id"),
]

SELF_EXTEND_VALIDATION = table(
    "self_extend_validation",
    "push-self-extend: each held-out validation push of a known object, judged by the library on its own: "
    "what the calibration (densities, temperature, thresholds) was chosen on.",
    [
        *_VISIT_KEYS,
        field("identified", pa.string(), "", "the most probable module after the push (uniform prior)"),
        field("correct", pa.bool_(), "", "whether that is the object's own module"),
        field("steps_to_identify", pa.float64(), "1",
              "steps after which the own module stays the most probable (NaN: not at the end)"),
        field("posterior_true", pa.float64(), "1", "posterior of the own module after the push"),
        field("novelty", pa.float64(), "1", "novelty score, −log E_av^norm of the open-loop prediction up to the "
              "first tumble, of the plausible module that explains the push best (NaN: the object moved too "
              "little before it tumbled)"),
        field("threshold", pa.float64(), "1", "that module's novelty threshold for a one-push visit"),
        field("explained_by", pa.string(), "", "that module"),
        field("would_create", pa.bool_(), "", "whether the push alone would make the learner add a module"),
        field("steady_steps", pa.int32(), "1", "steps of the push before the object first tumbles in a window of "
              "contact (the novelty score's horizon)"),
    ],
)

SELF_EXTEND_LEARNER = table(
    "self_extend_learner",
    "push-self-extend: what the learner predicted and decided on each push of the sequence, in order.",
    [
        field("order", pa.int32(), "", "position of the push in the sequence"),
        field("visit", pa.int32(), "", "visit of an object (the learner is told a new one begins, not which)"),
        field("push_in_visit", pa.int32(), "", "push within the visit, from 0"),
        *_VISIT_KEYS,
        field("known", pa.bool_(), "", "whether the starting library had a module of the object"),
        field("identified", pa.string(), "", "most probable module after the push, or the one created for it"),
        field("created", pa.bool_(), "", "whether this push made the learner add a module"),
        field("refined", pa.string(), "", "the module the push refined ('' none): a known module learns the "
              "visit's pushes when the visit ends, the visit's created module each push after its creation"),
        field("novelty", pa.float64(), "1",
              "mean novelty score (−log E_av^norm of the open-loop prediction up to the first tumble) of the "
              "visit's pushes so far under the plausible module that explains them best (NaN before a scored "
              "push and once the visit has a module of its own)"),
        field("threshold", pa.float64(), "1", "that module's novelty threshold; below it in every plausible "
              "module, a module is created"),
        field("explained_by", pa.string(), "", "that module ('' when there was no novelty to judge)"),
        field("created_from", pa.string(), "", "the module a module created on the push transferred from "
              "(the most probable then; '' no module created)"),
        field("contact_windows", pa.int32(), "1", "windows of the push in which the finger touched the object "
              "(the push's evidence; 0: it missed the object)"),
        field("steady_steps", pa.int32(), "1", "steps of the push before the object first tumbles in a window of "
              "contact (the novelty score's horizon)"),
        field("modules", pa.int32(), "1", "modules in the library after the push"),
        field("weight_top", pa.float64(), "1", "the largest module weight of the mixture that predicted the push"),
        field("module_before", pa.string(), "", "the module of that weight"),
        field("steps_to_identify", pa.float64(), "1",
              "steps after which the object's module (if the library had one) stays the most probable; NaN: not"),
        field("E_av_norm_mixture", pa.float64(), "1", "E_av^norm of the learner's mixture prediction of the push"),
    ],
)

SELF_EXTEND_BASELINES = table(
    "self_extend_baselines",
    "push-self-extend: per sequence push, the errors of an oracle module and of modules trained on the object's "
    "earlier sequence pushes, from scratch and from a transferred initialisation.",
    [
        field("trial", pa.int32(), "", "trial id"),
        field("pushes_seen", pa.int32(), "1", "pushes of the object in the sequence before this one"),
        field("E_av_norm_oracle", pa.float64(), "1",
              "E_av^norm of the module trained on the object's library (known) or oracle (new) pushes"),
        field("E_av_norm_scratch", pa.float64(), "1", "E_av^norm of a module trained on the pushes seen only"),
        field("E_av_norm_transfer", pa.float64(), "1",
              "E_av^norm of a module whose local and shape experts also learned from the most probable library "
              "module for the pushes seen"),
        field("transfer_from", pa.string(), "", "that module ('' on the first push)"),
        field("closest_known", pa.string(), "",
              "the library module, other than the object's own, of the lowest mean E_av^norm on its sequence pushes"),
        field("E_av_norm_closest_known", pa.float64(), "1", "E_av^norm of that module"),
    ],
)

SELF_EXTEND_TRANSFER = table(
    "self_extend_transfer",
    "push-self-extend: per new object, the errors on its held-out pushes of modules trained on its first sequence "
    "pushes, from scratch and by transfer, against the number of pushes (the oracle's for reference); and the "
    "errors of its transfer module and oracle on the held-out pushes of every other new object.",
    [
        field("object", pa.string(), "", "the new object"),
        field("judged", pa.string(), "", "the new object whose held-out pushes are judged (itself or another)"),
        field("pushes_seen", pa.int32(), "1", "sequence pushes of the object the modules learned from"),
        field("model", pa.string(), "", "'scratch', 'transfer' or 'oracle' (trained on the object's oracle pushes)"),
        field("held_out", pa.int32(), "1", "held-out pushes of the object judged"),
        field("E_av_norm_mean", pa.float64(), "1", "mean E_av^norm over them"),
        field("E_av_norm_median", pa.float64(), "1", "median E_av^norm over them"),
        field("E_av_norm_sem", pa.float64(), "1", "standard error of the mean (NaN for one push)"),
        field("transfer_from", pa.string(), "", "the module the transfer module learned from ('' other models)"),
    ],
)

SELF_EXTEND_SEPARATION = table(
    "self_extend_separation",
    "push-self-extend: per held-out push of a new object, its novelty score under the object's oracle and under "
    "every library module: whether the object's own module would predict it better than any known one.",
    [
        field("object", pa.string(), "", "the new object"),
        field("trial", pa.int32(), "", "trial id of the held-out push"),
        field("module", pa.string(), "", "'oracle' or the library module's name"),
        field("score", pa.float64(), "1",
              "the push's novelty score under the module, −log E_av^norm up to its steady horizon "
              "(`stages.push.novelty`; NaN where the object moves too little to score)"),
    ],
)

SELF_EXTEND_RESULTS = table(
    "self_extend_results",
    "push-self-extend: per push of the sequence, the true object, the module identified, whether one was created, "
    "and the errors of the mixture, the oracle and a module trained from scratch (and by transfer).",
    [*SELF_EXTEND_LEARNER, *list(SELF_EXTEND_BASELINES)[1:]],
)

SELF_EXTEND_SUMMARY = table(
    "self_extend_summary",
    "push-self-extend: per object of the sequence, identification, modules created and mean errors.",
    [
        field("object", pa.string(), "", "object"),
        field("known", pa.bool_(), "", "whether the starting library had a module of it"),
        field("pushes", pa.int32(), "1", "pushes in the sequence"),
        field("pushes_missed", pa.int32(), "1", "of them, pushes that never touched the object (no evidence)"),
        field("visits", pa.int32(), "1", "visits"),
        field("modules_created", pa.int32(), "1", "modules the learner created on its pushes"),
        field("identified_correctly", pa.float64(), "1", "share of pushes after which its own module was identified"),
        field("steps_to_identify_median", pa.float64(), "1", "median steps to identification"),
        field("E_av_norm_mixture", pa.float64(), "1", "mean E_av^norm of the learner's mixture"),
        field("E_av_norm_oracle", pa.float64(), "1", "mean E_av^norm of the oracle"),
        field("E_av_norm_scratch", pa.float64(), "1", "mean E_av^norm from scratch (pushes after the first)"),
        field("E_av_norm_transfer", pa.float64(), "1", "mean E_av^norm by transfer (pushes after the first)"),
        field("closest_known", pa.string(), "", "the library module, other than its own, that predicts it best"),
        field("E_av_norm_closest_known", pa.float64(), "1",
              "its mean E_av^norm: near the oracle's, the object moves like a known one"),
        field("oracle_score", pa.float64(), "1",
              "new objects: the oracle's mean novelty score on the object's held-out pushes (NaN for known ones)"),
        field("best_known", pa.string(), "", "new objects: the library module of the highest mean score on them"),
        field("best_known_score", pa.float64(), "1", "that mean score"),
        field("known_spread", pa.float64(), "1",
              "the spread of one push's score of a known object under its own module, pooled over the known objects "
              "(the calibration's)"),
        field("separable", pa.bool_(), "",
              "new objects: the oracle's mean score exceeds every library module's by more than `known_spread`"),
        field("miss", pa.bool_(), "", "a separable new object for which no module was created"),
        field("false_creations", pa.int32(), "1",
              "modules created for a known object, for a new object that is not separable, or beyond the first "
              "for a separable one"),
    ],
)

SELF_EXTEND_POSTERIORS = table(
    "self_extend_posteriors",
    "push-self-extend: the posterior over the library's modules before each push and after each window.",
    [
        field("order", pa.int32(), "", "position of the push in the sequence"),
        *_VISIT_KEYS,
        field("window", pa.int32(), "", "windows judged so far"),
        field("step", pa.int32(), "", "steps into the push"),
        field("module", pa.string(), "", "module"),
        field("posterior", pa.float64(), "1", "its posterior probability"),
    ],
)

SELF_EXTEND_SCORES = table(
    "self_extend_scores",
    "push-self-extend: each module's novelty score of each push judged (pushes of a visit that has a module of "
    "its own are not judged).",
    [
        field("order", pa.int32(), "", "position of the push in the sequence"),
        *_VISIT_KEYS,
        field("module", pa.string(), "", "module"),
        field("score", pa.float64(), "1", "−log E_av^norm of its open-loop prediction of the push up to the first "
                                          "tumble (NaN: the object moved too little to score)"),
    ],
)

SELF_EXTEND_EXPLORATION = table(
    "self_extend_exploration",
    "push-self-extend: each push made in an exploration session, choosing among candidate pushes by expected "
    "information, by module disagreement or at random, until the context is identified.",
    [
        field("length", pa.string(), "", "'whole' pushes, or 'short' ones: stopped after their first window in which "
              "the finger reaches the object where it rests"),
        field("object", pa.string(), "", "the known object pushed"),
        field("session", pa.int32(), "", "session (both policies meet the same candidates)"),
        field("policy", pa.string(), "", "'information', 'disagreement' or 'random'"),
        field("candidates", pa.int32(), "1", "candidate pushes the session offered"),
        field("trial", pa.int32(), "", "the push made"),
        field("push", pa.int32(), "1", "pushes made so far"),
        field("score", pa.float64(), "1", "the push's score when chosen [nats]: its expected information about the "
              "context, or the log likelihood the modules would lose on each other's predictions (posterior-weighted)"),
        field("posterior_true", pa.float64(), "1", "the own module's posterior after it"),
        field("identified", pa.bool_(), "", "whether the context counts as identified after it"),
    ],
)

SELF_EXTEND_THRESHOLDS = table(
    "self_extend_thresholds",
    "push-self-extend: the novelty thresholds chosen on the validation pushes, per module and visit length.",
    [
        field("module", pa.string(), "", "module ('*': any module without held-out pushes, i.e. created ones)"),
        field("pushes", pa.int32(), "1", "scored pushes of the visit so far"),
        field("threshold", pa.float64(), "1", "mean novelty score of the visit's scored pushes below which the module "
              "does not explain the visit"),
    ],
)

SELF_EXTEND_EXPLORATION_SUMMARY = table(
    "self_extend_exploration_summary",
    "push-self-extend: per known object and policy, the pushes exploration sessions needed to identify the context.",
    [
        field("length", pa.string(), "", "'whole' pushes, or 'short' ones: stopped after their first window in which "
              "the finger reaches the object where it rests"),
        field("object", pa.string(), "", "the known object pushed"),
        field("policy", pa.string(), "", "'information', 'disagreement' or 'random'"),
        field("sessions", pa.int32(), "1", "sessions"),
        field("identified", pa.int32(), "1", "sessions that identified the context before the candidates ran out"),
        field("pushes_mean", pa.float64(), "1", "mean pushes made (all of them where it was not identified)"),
        field("pushes_median", pa.float64(), "1", "median pushes made"),
        field("first_push_identified", pa.float64(), "1", "share of sessions identified by the first push"),
    ],
)

SELF_EXTEND_EXPLORATION_COMPARISON = table(
    "self_extend_exploration_comparison",
    "push-self-extend: each exploration policy against random pushes, session by session on the same candidates, "
    "per known object and over all.",
    [
        field("length", pa.string(), "", "'whole' pushes, or 'short' ones: stopped after their first window in which "
              "the finger reaches the object where it rests"),
        field("object", pa.string(), "", "the known object, or 'all'"),
        field("policy", pa.string(), "", "'information' or 'disagreement'"),
        field("sessions", pa.int32(), "1", "sessions"),
        field("pushes_policy", pa.float64(), "1", "mean pushes to identification, choosing by the policy"),
        field("pushes_random", pa.float64(), "1", "mean pushes to identification, choosing at random"),
        field("fewer", pa.int32(), "1", "sessions where the policy needed fewer pushes"),
        field("same", pa.int32(), "1", "sessions where both needed as many"),
        field("more", pa.int32(), "1", "sessions where the policy needed more"),
        field("p_value", pa.float64(), "1", "two-sided sign test of fewer against more"),
    ],
)
