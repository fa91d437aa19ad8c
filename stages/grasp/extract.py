"""Stage `extract-grasps`: grasp recordings → the `grasp_sequences` and `grasps` tables, and Rerun.

Per sample, each pad's image is reduced to its six image moments (Eq. 5 of the TRO paper), the
features the stability classifiers learn from; the images themselves stay in the MCAP. Rerun shows
a few grasps per object and strategy (stable and unstable alike): the hand and the object in 3D
over the grasp's samples, and the six pads as images.
"""

from __future__ import annotations

import json
from contextlib import contextmanager
from pathlib import Path

import cv2
import numpy as np
import pandas as pd

from schemas.channels import GRASP_TOPICS
from schemas.errors import InputError
from schemas.tables import table_schema
from stages.common import se3
from stages.common.mcap_io import RecordingReader
from stages.common.parquet_io import write_table
from stages.common.figures import save_figure
from stages.common.rerun_log import Recording
from stages.grasp import hand
from stages.grasp.execution import analytic_stable
from stages.grasp.kinematics import LINKS, HandKinematics
from stages.grasp.moments import MOMENTS, image_moments
from stages.grasp.objects import grasp_object
from stages.grasp.physical_test import LEVELS
from stages.grasp.tactile import DISTAL, PROXIMAL, TactileParams, contact_summary

TEXEL_PIXELS = 8  # each texel as an 8 × 8 block in the viewer
ROW_SPACING = 0.5  # m between the grasps shown side by side
GAP_BGR = (90, 90, 90)  # between the pads in the tactile picture


def extract_grasps(out_dir: Path, inputs: dict, *, rerun_grasps: int = 2, blueprint: dict | None = None) -> dict:
    """Tables of every grasp in `inputs["episodes"]`; `rerun/grasps.rrd` with up to `rerun_grasps`
    stable and as many unstable grasps per object and strategy.

    Returns:
        Counts for the manifest.
    """
    sequences, grasps, images, attempts = [], [], {}, []
    for path in inputs["episodes"]:
        frame, rows, pads = read_grasp_recording(path)
        sequences.append(frame)
        grasps.append(rows)
        images.update(pads)
        attempts.append(_attempts(path))
    sequences = _concat(sequences, "grasp_sequences")
    grasps = _concat(grasps, "grasps")
    counts = grasp_counts(grasps, pd.DataFrame(attempts))
    tables = out_dir / "tables"
    write_table(sequences, tables / "grasp_sequences.parquet", "grasp_sequences")
    write_table(grasps, tables / "grasps.parquet", "grasps")
    write_table(counts, tables / "grasp_counts.parquet", "grasp_counts")
    _plot_levels(counts, out_dir / "figures" / "grasp_levels.png")
    if len(grasps):
        checked = sensor_check_grasp(grasps)
        plot_pads(checked, {name: stack[-1] for name, stack in images[checked["grasp"]]["pads"].items()},
                  out_dir / "figures" / "pads.png")
    shown = _chosen(grasps, rerun_grasps)
    with Recording(out_dir / "rerun" / "grasps.rrd", "dexter", "grasp-sim", blueprint=blueprint) as rec, \
            HandKinematics() as kinematics:
        for slot, (_, grasp) in enumerate(shown.iterrows()):
            _log_grasp(rec, kinematics, slot, grasp, sequences[sequences["grasp"] == grasp["grasp"]],
                       images[grasp["grasp"]])
    return {"grasps": len(grasps), "samples": len(sequences), "stable": int(grasps["stable"].sum()),
            "shown in rerun": len(shown)}


def read_grasp_recording(path: Path) -> tuple[pd.DataFrame, pd.DataFrame, dict[str, dict]]:
    """One grasp recording as rows of the `grasp_sequences` and `grasps` tables, and per grasp
    its pad images (pad name → (samples, rows, cols)) and palm and object poses per sample.

    Raises:
        InputError: naming the file and the topic, if a grasp channel is missing, a message lacks
            a key or holds a value of the wrong kind, or a grasp's samples do not line up across
            its channels.
    """
    with RecordingReader(path) as reader:
        reader.require(GRASP_TOPICS)
        sensor = _sensor(path, reader.metadata())
        tactile_times, tactile = _messages(reader, "/grasp/tactile")
        joint_times, joints = _messages(reader, "/grasp/joints")
        hand_times, _, hand_p, hand_q = reader.poses("/grasp/hand_pose")
        object_times, _, object_p, object_q = reader.poses("/grasp/object_pose")
        _, results = _messages(reader, "/grasp/result")
    for topic, times in (("/grasp/joints", joint_times), ("/grasp/hand_pose", hand_times),
                         ("/grasp/object_pose", object_times)):
        if not np.array_equal(times, tactile_times):
            raise InputError(f"{len(times)} samples that do not match the {len(tactile)} tactile frames' times",
                             source=path, field=topic)
    with _malformed(path, "/grasp/result"):
        counts = [int(result["samples"]) for result in results]
    if sum(counts) != len(tactile):
        raise InputError("the results' sample counts do not add up to the tactile frames", source=path,
                         field="/grasp/result")
    rows, extras, contact, start = [], {}, [], 0
    for result, count in zip(results, counts):
        grasp, window = result["grasp"], slice(start, start + count)
        with _malformed(path, "/grasp/tactile"):
            frames = tactile[window]
            if any(m["grasp"] != grasp for m in frames):
                raise ValueError(f"samples of grasp '{grasp}' are out of order")
            pads = {pad.name: _pad_images(pad, [m["pads"][pad.name] for m in frames]) for pad in hand.PADS}
            columns = {"grasp": grasp, "sample": [int(m["sample"]) for m in frames],
                       "t": [float(m["t"]) for m in frames]}
        with _malformed(path, "/grasp/joints"):
            if any(m["grasp"] != grasp or list(m["names"]) != list(hand.JOINTS) for m in joints[window]):
                raise ValueError(f"joints of grasp '{grasp}' are out of order or not named {list(hand.JOINTS)}")
            positions = np.array([m["positions"] for m in joints[window]], dtype=float).reshape(count, len(hand.JOINTS))
        contact.append(contact_summary([stack[-1] for stack in pads.values()], sensor))
        for name, stack in pads.items():
            for moment, values in zip(MOMENTS, image_moments(stack).T):
                columns[f"{name}_{moment}"] = values
        for k, joint in enumerate(hand.JOINTS):
            columns[f"joint_{joint}"] = positions[:, k]
        rows.append(pd.DataFrame(columns))
        extras[grasp] = {"pads": pads, "hand": (hand_p[window], hand_q[window]),
                         "object": (object_p[window], object_q[window])}
        start += count
    sequences = pd.concat(rows, ignore_index=True) if rows else _empty("grasp_sequences")
    with _malformed(path, "/grasp/result"):
        grasps = _grasp_rows(results, hand_p, hand_q, object_p, object_q) if results else _empty("grasps")
    if results:
        grasps["pressed_texels"], grasps["saturated_fraction"] = np.array(contact).T
    return sequences, grasps, extras


def _sensor(path: Path, metadata: dict) -> TactileParams:
    """The pads' sensor model the recording was made with (its noise and saturation)."""
    with _malformed(path, "metadata"):
        recorded = json.loads(metadata["grasps"]["tactile"])
        return TactileParams(noise=float(recorded["noise"]), saturation=int(recorded["saturation"]))


def _messages(reader: RecordingReader, topic: str) -> tuple[np.ndarray, list[dict]]:
    times, messages = [], []
    for log_time, _, message in reader.messages(topic):
        times.append(log_time)
        messages.append(message)
    return np.asarray(times, dtype=np.int64), messages


def _pad_images(pad: hand.Pad, images: list) -> np.ndarray:
    """(samples, rows, cols) texel counts of one pad, checked against its shape and the 12-bit range."""
    stack = np.array(images, dtype=np.int64)
    if stack.shape[1:] != (pad.shape.rows, pad.shape.cols):
        raise ValueError(f"pad '{pad.name}' has images of shape {stack.shape[1:]}, not "
                         f"{(pad.shape.rows, pad.shape.cols)}")
    if stack.size and (stack.min() < 0 or stack.max() > 4095):
        raise ValueError(f"pad '{pad.name}' has texels outside 0..4095")
    return stack.astype(np.uint16)


@contextmanager
def _malformed(path: Path, topic: str):
    """Turns a message's missing key or wrong kind of value into a one-line error naming the topic."""
    try:
        yield
    except (KeyError, TypeError, ValueError, IndexError) as error:
        detail = f"lacks key {error}" if isinstance(error, KeyError) else str(error)
        raise InputError(f"malformed message: {detail}", source=path, field=topic) from None


def _empty(table: str) -> pd.DataFrame:
    return table_schema(table).empty_table().to_pandas()


def _concat(frames: list[pd.DataFrame], table: str) -> pd.DataFrame:
    """The recordings' rows of `table` in one frame (a recording may hold no grasp)."""
    filled = [frame for frame in frames if len(frame)]
    return pd.concat(filled, ignore_index=True) if filled else _empty(table)


def _attempts(path: Path) -> dict:
    """The attempt counts a grasp recording's metadata holds, with its object and strategy."""
    with RecordingReader(path) as reader:
        metadata = reader.metadata()
    with _malformed(path, "metadata"):
        counts = {key: int(metadata["attempts"][key]) for key in ("attempts", "misses")}
        return {"object": metadata["grasps"]["object"], "strategy": metadata["grasps"]["strategy"], **counts}


def grasp_counts(grasps: pd.DataFrame, attempts: pd.DataFrame) -> pd.DataFrame:
    """Per object and strategy: attempts, misses, recorded grasps by class and by level, how often
    the analytic label agrees with the physical one, and how much of the pads the presses reached."""
    keys = ["object", "strategy"]
    tried = attempts.groupby(keys, sort=True)[["attempts", "misses"]].sum()
    levels = pd.crosstab([grasps["object"], grasps["strategy"]], grasps["level"]).reindex(columns=LEVELS, fill_value=0)
    classes = grasps.groupby(keys)["stable"].agg(grasps="size", stable="sum")
    classes["unstable"] = classes["grasps"] - classes["stable"]
    classes["stable_analytic"] = grasps.groupby(keys)["stable_analytic"].sum()
    table = tried.join(classes, how="left").join(levels, how="left").fillna(0).astype("int64")
    agree = (grasps["stable"] == grasps["stable_analytic"]).groupby([grasps["object"], grasps["strategy"]]).mean()
    contact = grasps.groupby(keys)[["pressed_texels", "saturated_fraction"]].mean()
    return table.join(agree.rename("labels_agree"), how="left").join(contact, how="left").reset_index()


def _plot_levels(counts: pd.DataFrame, path: Path) -> None:
    """Stacked bars: how far each object's and strategy's grasps got in the physical test."""
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(figsize=(max(6.0, 2.5 + 0.9 * len(counts)), 4.0))
    labels = [f"{o}\n{s}" for o, s in zip(counts["object"], counts["strategy"])]
    bottom = np.zeros(len(counts))
    colours = plt.get_cmap("RdYlGn")(np.linspace(0.05, 0.95, len(LEVELS)))
    for level, colour in zip(LEVELS, colours):
        axes.bar(labels, counts[level], bottom=bottom, color=colour, label=level)
        bottom += counts[level].to_numpy()
    axes.axhline(0, color="black", linewidth=0.5)
    axes.set_ylabel("recorded grasps")
    axes.set_title("Last stage of the physical test passed")
    axes.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    axes.tick_params(axis="x", labelsize=8)
    save_figure(figure, path)


def _grasp_rows(results: list[dict], hand_p, hand_q, object_p, object_q) -> pd.DataFrame:
    rows, last = [], -1
    for result in results:
        last += result["samples"]
        row = {key: result[key] for key in ("grasp", "object", "scale", "placement", "strategy", "preshape",
                                            "approach_angle",
                                            "standoff", "samples", "level", "stable", "epsilon_force",
                                            "epsilon_torque")}
        row.update(zip(("preshape_rotation", "preshape_proximal", "preshape_distal"), result["preshape_joints"]))
        row.update(zip(("approach_x", "approach_y", "approach_z"), result["approach"]))
        for prefix, position, quat in (("pose", result["object_hand_position"], result["object_hand_quat"]),
                                       ("hand", hand_p[last], hand_q[last]),
                                       ("object_pose", object_p[last], object_q[last])):
            row.update(zip([f"{prefix}_{s}" for s in ("x", "y", "z", "qx", "qy", "qz", "qw")], [*position, *quat]))
        for key in ("slip_translation", "slip_rotation", "epsilon_cmc"):
            row[key] = np.nan if result[key] is None else result[key]
        row["stable_analytic"] = analytic_stable(row)
        rows.append(row)
    return pd.DataFrame(rows)


def sensor_check_grasp(grasps: pd.DataFrame) -> pd.Series:
    """The grasp a user would check the pads on: the first cylinder side grasp (a real pad shows
    a stripe there), else the first grasp."""
    side = grasps[(grasps["object"] == "cylinder") & (grasps["strategy"] == "side")]
    return (side if len(side) else grasps).iloc[0]


def plot_pads(grasp: pd.Series, images: dict[str, np.ndarray], path: Path) -> None:
    """The six pads' readings at the static state, laid out as on the fingers (distal above
    proximal, the tip at the top), with how many texels the press reached."""
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(2, len(hand.FINGERS), figsize=(7.5, 6.5), layout="constrained",
                                gridspec_kw={"height_ratios": [DISTAL.rows, PROXIMAL.rows]})
    for column, finger in enumerate(hand.FINGERS):
        for row, segment in enumerate(("distal", "proximal")):
            shown = axes[row][column].imshow(np.flipud(images[f"{finger}_{segment}"]), cmap="inferno", vmin=0,
                                             vmax=4095, interpolation="nearest")
            axes[row][column].set_title(f"{finger} {segment}", fontsize=9)
            axes[row][column].set_xticks([])
            axes[row][column].set_yticks([])
    figure.colorbar(shown, ax=axes, shrink=0.6, label="reading (12-bit counts)")
    figure.suptitle(f"{grasp['grasp']}: {grasp['object']} {grasp['strategy']} grasp at its static state\n"
                    f"{grasp['pressed_texels']:.1f} texels pressed per pad touched, "
                    f"{100 * grasp['saturated_fraction']:.1f} % of them saturated", fontsize=10)
    save_figure(figure, path)


def _chosen(grasps: pd.DataFrame, per_class: int) -> pd.DataFrame:
    """The first `per_class` stable and unstable grasps of each object and strategy."""
    return grasps.groupby(["object", "strategy", "stable"], sort=True).head(per_class)


def _log_grasp(rec: Recording, kinematics: HandKinematics, slot: int, grasp: pd.Series, samples: pd.DataFrame,
               extra: dict) -> None:
    """Grasp number `slot` of the recording, set apart from the others by `slot` × `ROW_SPACING` in
    the world and by its tactile mosaic's width in the image view."""
    root = f"world/{grasp['grasp']}"
    model = grasp_object(grasp["object"], grasp["scale"])
    vertices, faces = model.mesh()
    rec.mesh(f"{root}/object", vertices, faces, color=model.color)
    rec.box(f"{root}/hand/palm", (hand.PALM_RADIUS, hand.PALM_RADIUS, hand.PALM_DEPTH / 2), (90, 90, 100))
    lengths = {link: hand.PROXIMAL_LENGTH if "proximal" in link else hand.DISTAL_LENGTH for link in LINKS}
    for link, length in lengths.items():
        rec.box(f"{root}/hand/{link}", (hand.SEGMENT_THICKNESS / 2, hand.SEGMENT_WIDTH / 2, length / 2),
                (160, 160, 170))
    joints = samples[[f"joint_{j}" for j in hand.JOINTS]].to_numpy()
    hand_p, hand_q = extra["hand"]
    object_p, object_q = extra["object"]
    pads = extra["pads"]
    mosaic_width = tactile_mosaic({name: stack[0] for name, stack in pads.items()}).shape[1]
    for k, (sample, t) in enumerate(zip(samples["sample"], samples["t"])):
        rec.set_time(int(sample), float(t))
        if k == 0:
            rec.pose(root, (slot * ROW_SPACING, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0))
            rec.pose(f"tactile/{grasp['grasp']}", (slot * (mosaic_width + TEXEL_PIXELS), 0.0, 0.0), (0, 0, 0, 1.0))
            rec.text(f"{root}/label", f"{grasp['object']}, {grasp['strategy']} grasp, {grasp['preshape']} preshape: "
                     f"{grasp['level']} ({'stable' if grasp['stable'] else 'unstable'})")
        rec.pose(f"{root}/object", object_p[k], object_q[k])
        T_hand = se3.from_pos_quat(hand_p[k], hand_q[k])
        palm = T_hand @ se3.from_euler6([0, 0, 0, 0, 0, -hand.PALM_DEPTH / 2])
        rec.pose(f"{root}/hand/palm", *se3.to_pos_quat(palm))
        for link, T_link in zip(LINKS, kinematics.link_poses(T_hand, joints[k])):
            centre = T_link @ se3.from_euler6([0, 0, 0, 0, 0, lengths[link] / 2])
            rec.pose(f"{root}/hand/{link}", *se3.to_pos_quat(centre))
        rec.image(f"tactile/{grasp['grasp']}/pads", tactile_mosaic({name: stack[k] for name, stack in pads.items()}))
        rec.scalar(f"metrics/{grasp['grasp']}/pressure", float(sum(stack[k].sum() for stack in pads.values())))


def tactile_mosaic(images: dict[str, np.ndarray]) -> np.ndarray:
    """The six pads as one colour-mapped BGR picture: a column per finger, the distal pad above the
    proximal one (as they sit on an upright finger), each texel a block of pixels, 12-bit counts
    mapped onto the colour scale, grey between the pads."""
    columns = []
    for finger in hand.FINGERS:
        distal = np.flipud(images[f"{finger}_distal"]).astype(float)  # rows run from the joint: tip on top
        proximal = np.flipud(images[f"{finger}_proximal"]).astype(float)
        columns.append(np.vstack([distal, np.full((1, proximal.shape[1]), np.nan), proximal]))
    height = max(len(column) for column in columns)
    columns = [np.vstack([c, np.full((height - len(c), c.shape[1]), np.nan)]) for c in columns]
    spacer = np.full((height, 1), np.nan)
    texels = np.hstack([part for column in columns for part in (column, spacer)][:-1])
    gaps = np.isnan(texels)
    scaled = cv2.convertScaleAbs(np.nan_to_num(texels), alpha=255.0 / 4095.0)
    picture = cv2.applyColorMap(scaled, cv2.COLORMAP_INFERNO)
    picture[gaps] = GAP_BGR
    return cv2.resize(picture, None, fx=TEXEL_PIXELS, fy=TEXEL_PIXELS, interpolation=cv2.INTER_NEAREST)
