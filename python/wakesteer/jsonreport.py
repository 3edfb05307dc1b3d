"""The tools' one way to hand over a report: one JSON line on stdout, and the same line in a file
when --json FILE was given."""
from __future__ import annotations

import json
import pathlib
from typing import Optional


def emit(report, json_path: Optional[str] = None) -> None:
    text = json.dumps(report)
    if json_path:
        pathlib.Path(json_path).write_text(text + "\n")
    print(text)
