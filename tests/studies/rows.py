"""A study folder's results.csv read back, without the columns that differ between runs
of the same seed (wall time, paths)."""

from __future__ import annotations

import csv
import io
from pathlib import Path

VOLATILE = frozenset({"wall_time_s", "run_dir"})


def study_rows(folder: Path) -> list[dict[str, str]]:
    """results.csv's rows, the :data:`VOLATILE` columns dropped."""
    rows = list(csv.DictReader(io.StringIO((Path(folder) / "results.csv").read_text())))
    return [{k: v for k, v in r.items() if k not in VOLATILE} for r in rows]
