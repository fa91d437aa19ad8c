"""Where Dexter keeps its state: `DEXTER_HOME`, by default the project's ignored `.dexter/` folder."""

from __future__ import annotations

import os
from pathlib import Path

PROJECT_ROOT = Path(__file__).resolve().parents[2]


def dexter_home() -> Path:
    """The folder for caches, Prefect's database and results, registered objects and the model key."""
    return Path(os.environ.get("DEXTER_HOME", PROJECT_ROOT / ".dexter")).resolve()
