"""The train/test splits of the grasp papers' experiments (TRO paper, Section V).

Every test names the node it judges and the node it was trained on. A node is an object (in
`known` and `unknown`, all its strategies pooled, as the papers' real-data tables), or, in the
other experiments, `object/strategy` when the data hold more than one strategy (the paper's
"cylinder side"):

- `known`: one classifier per node, cross-validated on that node's grasps (Tables II, VII);
- `unknown`: trained on every other object, tested on the held-out one;
- `all`: one classifier over every grasp, cross-validated;
- `samples`: `known` on balanced subsets of each node of `sizes` grasps (Tables I, VI);
- `primitive`: trained on all grasps of a primitive (box, cylinder, sphere; or all of them pooled,
  `primitives`), tested on each natural object's grasps of the same strategy (`JUDGES`), beside
  the natural object's own cross-validation (Tables III, V, VIII, X);
- `hierarchy`: the information hierarchy of Fig. 1 (Tables IV, IX): level 1 the root (all
  primitives, random approach: the `spherical` strategy), level 2 each primitive under `spherical`,
  level 3 each primitive under each other strategy, each cross-validated.

Folds are stratified, so every training and test set keeps the data's balance of stable and
unstable grasps; the same seed gives the same splits.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
from sklearn.model_selection import StratifiedKFold

from schemas.errors import InputError
from stages.grasp.features import GraspData

EXPERIMENTS = ("known", "unknown", "all", "samples", "primitive", "hierarchy")
PRIMITIVES = ("box", "cylinder", "sphere")
RANDOM_APPROACH = "spherical"  # the strategy whose approach vector is drawn from a sphere: the paper's "sph."
JUDGES = {"box": "side", "sphere": "side"}
"""A primitive's own strategy → the natural objects' strategy its classifier judges: the TRO
paper's Table V sets the box's and the sphere's level-3 grasps ("box side", "sphere side") beside
the natural objects' side grasps. Any other strategy judges its own kind."""


@dataclass(frozen=True)
class Test:
    """One fit-and-judge of an experiment: masks over the data's grasps."""

    node: str  # what is judged
    trained_on: str  # what the classifier learnt from: `own` (the node itself), `others`, or a node
    samples: int  # grasps the node's tests draw from (the `samples` experiment's size)
    fold: int
    train: np.ndarray
    test: np.ndarray


def splits(data: GraspData, experiment: str, folds: int, seed: int, sizes: tuple[int, ...] = ()) -> Iterator[Test]:
    """Every test of `experiment` on `data`, in a fixed order."""
    nodes = node_names(data)
    if experiment == "known":
        for node in sorted(set(data.grasps["object"])):
            yield from _cross_validated(data, node, np.flatnonzero(data.grasps["object"] == node), folds, seed)
    elif experiment == "unknown":
        objects = data.grasps["object"].to_numpy()
        for node in sorted(set(objects)):
            yield Test(node, "others", len(objects), 0, objects != node, objects == node)
    elif experiment == "all":
        yield from _cross_validated(data, "all", np.arange(len(nodes)), folds, seed, trained_on="all")
    elif experiment == "samples":
        yield from _learning_curve(data, nodes, sizes, folds, seed)
    elif experiment == "primitive":
        yield from _primitive_transfer(data, nodes, folds, seed)
    elif experiment == "hierarchy":
        yield from _hierarchy(data, folds, seed)
    else:
        raise InputError(f"unknown experiment '{experiment}' (known: {', '.join(EXPERIMENTS)})", source="config",
                         field="experiments")


def node_names(data: GraspData, with_strategy: bool | None = None) -> np.ndarray:
    """(N,) each grasp's node: its object, or `object/strategy` if the data mix strategies (or
    `with_strategy` says so)."""
    objects, strategies = data.grasps["object"].astype(str), data.grasps["strategy"].astype(str)
    if with_strategy is None:
        with_strategy = strategies.nunique() > 1
    return (objects + "/" + strategies if with_strategy else objects).to_numpy()


def hierarchy_level(node: str) -> int:
    """1 for the root, 2 for a primitive under the random approach, 3 for a primitive under a chosen one."""
    return 1 if node == "root" else 2 if node.endswith("/" + RANDOM_APPROACH) else 3


def _cross_validated(data: GraspData, node: str, members: np.ndarray, folds: int, seed: int,
                     samples: int | None = None, trained_on: str = "own") -> Iterator[Test]:
    labels = data.labels[members]
    rarer = np.bincount(labels, minlength=2).min()
    if rarer < folds:
        raise InputError(f"'{node}' has {rarer} grasps of its rarer class, fewer than the {folds} folds",
                         source="config", field="folds")
    cv = StratifiedKFold(folds, shuffle=True, random_state=seed)
    for fold, (train, test) in enumerate(cv.split(members, labels)):
        yield Test(node, trained_on, samples or len(members), fold, _mask(len(data.labels), members[train]),
                   _mask(len(data.labels), members[test]))


def _learning_curve(data: GraspData, nodes: np.ndarray, sizes: tuple[int, ...], folds: int,
                    seed: int) -> Iterator[Test]:
    if not sizes:
        raise InputError("the samples experiment needs training-set sizes", source="config", field="sizes")
    for node in sorted(set(nodes)):
        members = np.flatnonzero(nodes == node)
        by_class = [members[data.labels[members] == label] for label in (0, 1)]
        for size in sizes:
            half = size // 2
            if min(len(share) for share in by_class) < half:
                raise InputError(f"'{node}' has {min(len(s) for s in by_class)} grasps of its rarer class, fewer "
                                 f"than half of {size}", source="config", field="sizes")
            rng = np.random.default_rng([seed, size])
            drawn = np.sort(np.concatenate([rng.choice(share, half, replace=False) for share in by_class]))
            yield from _cross_validated(data, node, drawn, folds, seed, samples=size)


def _primitive_transfer(data: GraspData, nodes: np.ndarray, folds: int, seed: int) -> Iterator[Test]:
    objects, strategies = data.grasps["object"].to_numpy(), data.grasps["strategy"].to_numpy()
    mixed = len(set(strategies)) > 1
    primitive = np.isin(objects, PRIMITIVES)
    found = False
    judged_by = np.array([JUDGES.get(s, s) if p else s for s, p in zip(strategies, primitive)])
    for strategy in sorted(set(strategies[~primitive])):
        here = strategies == strategy
        trainers = [(node, primitive & (nodes == node)) for node in sorted(set(nodes[primitive & (judged_by == strategy)]))]
        if len(trainers) > 1:
            trainers.append((f"primitives/{strategy}" if mixed else "primitives", primitive & (judged_by == strategy)))
        for tested in sorted(set(nodes[here & ~primitive])):
            members = here & (nodes == tested)
            for trained_on, train in trainers:
                found = True
                yield Test(tested, trained_on, int(members.sum()), 0, train, members)
            if trainers:
                yield from _cross_validated(data, tested, np.flatnonzero(members), folds, seed)
    if not found:
        raise InputError(f"the primitive experiment needs grasps of a primitive ({', '.join(PRIMITIVES)}) and of "
                         "another object under the same strategy", source="config", field="objects")


def _hierarchy(data: GraspData, folds: int, seed: int) -> Iterator[Test]:
    objects, strategies = data.grasps["object"].to_numpy(), data.grasps["strategy"].to_numpy()
    nodes = node_names(data, with_strategy=True)
    primitive = np.isin(objects, PRIMITIVES)
    root = np.flatnonzero(primitive & (strategies == RANDOM_APPROACH))
    if len(root) == 0:
        raise InputError(f"the hierarchy needs grasps of the primitives under the '{RANDOM_APPROACH}' strategy",
                         source="config", field="strategies")
    yield from _cross_validated(data, "root", root, folds, seed)
    below = sorted(set(nodes[primitive]), key=lambda node: (hierarchy_level(node), node))
    for node in below:
        yield from _cross_validated(data, node, np.flatnonzero(nodes == node), folds, seed)


def _mask(n: int, index: np.ndarray) -> np.ndarray:
    mask = np.zeros(n, dtype=bool)
    mask[index] = True
    return mask
