"""Where Dexter keeps its state, and the Prefect settings that keep Prefect's state there too.

Prefect reads its settings from the environment when it is first imported, so `configure_prefect`
must run before any `import prefect`. Everything lands in the project's ignored `.dexter/` folder
(or `DEXTER_HOME`), never in the user's home; a `PREFECT_API_URL` the user set is respected.
"""

from __future__ import annotations

import os
from pathlib import Path

from stages.common.home import PROJECT_ROOT, dexter_home

__all__ = ["PROJECT_ROOT", "cache_dir", "configure_prefect", "dexter_home"]


def cache_dir() -> Path:
    """Content-addressed stage outputs, one folder per cache key."""
    return dexter_home() / "cache"


def configure_prefect() -> None:
    """Point Prefect at the project's folders, quietly, unless the user configured it already."""
    home = dexter_home()
    defaults = {
        "PREFECT_HOME": str(home / "prefect"),
        "PREFECT_LOCAL_STORAGE_PATH": str(home / "prefect" / "storage"),
        "PREFECT_RESULTS_PERSIST_BY_DEFAULT": "true",
        # The telemetry insert is what printed "database is locked" on first runs.
        "PREFECT_SERVER_ANALYTICS_ENABLED": "false",
        "PREFECT_LOGGING_LEVEL": "WARNING",
        "PREFECT_LOGGING_TO_API_WHEN_MISSING_FLOW": "ignore",
        "PREFECT_SERVER_EPHEMERAL_STARTUP_TIMEOUT_SECONDS": "90",
        "PREFECT_TASKS_REFRESH_CACHE": "false",
    }
    for key, value in defaults.items():
        os.environ.setdefault(key, value)
    (home / "prefect").mkdir(parents=True, exist_ok=True)
