"""Figures written the way every table is: atomically, so a reader never sees half a PNG."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # no display: stages run on workers and in CI
import matplotlib.pyplot as plt  # noqa: E402

from stages.common.atomic import AtomicFile  # noqa: E402


def save_figure(figure: plt.Figure, path: Path) -> None:
    """Lay out `figure` (unless it brings its own layout engine), write it to `path` as PNG at its
    own resolution (atomically), free it."""
    if figure.get_layout_engine() is None:
        figure.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    with AtomicFile(path) as out:
        figure.savefig(out.file, format="png")
    plt.close(figure)
