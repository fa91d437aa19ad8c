"""Rerun viewer layouts, one per flow, declared in one place.

Only the layout *parameters* live here; the blueprints themselves are built by
``stages.common.rerun_log``, the one module that imports Rerun, so a Rerun
upgrade never touches this file.
"""

from __future__ import annotations

from schemas.errors import InputError
from stages.common.rerun_log import Blueprint, spatial_and_series_blueprint

FLOW_BLUEPRINTS: dict[str, dict[str, str]] = {
    # Scene under "world", time series under "metrics".
    "demo": dict(spatial_origin="world", series_origin="metrics"),
    # As demo, plus the simulated camera: pinhole at "camera", frames at "camera/image".
    # Per test trial: ground truth solid, each predictor a wireframe; E_t series under "metrics".
    "push-exp": dict(spatial_origin="world", series_origin="metrics"),
    "push-sim": dict(spatial_origin="world", series_origin="metrics", image_origin="camera/trial_0000"),
    # Per episode under world/trial_N: the camera with its frames and every tracker's projected
    # wireframe; confidences under metrics. The image view follows the recording's first episode.
    "track": dict(spatial_origin="world", series_origin="metrics"),
    # The shown grasps side by side under world/GRASP: object and hand over the grasp's samples;
    # beside it, each grasp's six pads as one image under tactile/GRASP, in the same order.
    "grasp-sim": dict(spatial_origin="world", series_origin="metrics", image_origin="tactile"),
    # The sequence of pushes on one step timeline: each push's object and the mixture's prediction
    # under world/push_N, the posterior over modules under posterior, creation events under events.
    "push-self-extend": dict(spatial_origin="world", series_origin="posterior", text_origin="events"),
}
"""Keyword arguments of ``spatial_and_series_blueprint`` for each flow name."""


def blueprint_for(flow: str) -> Blueprint:
    """Build the default viewer layout stored in a flow's recordings.

    Args:
        flow: a flow name, a key of ``FLOW_BLUEPRINTS``.

    Returns:
        The flow's blueprint, to pass to ``Recording(..., blueprint=...)``.

    Raises:
        InputError: if the flow has no declared layout.
    """
    try:
        params = FLOW_BLUEPRINTS[flow]
    except KeyError:
        known = ", ".join(sorted(FLOW_BLUEPRINTS))
        raise InputError(f"no Rerun blueprint for flow {flow!r}; known flows: {known}", source="flow") from None
    return spatial_and_series_blueprint(**params)
