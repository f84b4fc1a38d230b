"""Writing a benchmark's figures: JSON, atomically (a temporary file renamed into place)."""
from __future__ import annotations

import json
import os


def write_json(path, result):
    tmp = f"{path}.tmp"
    with open(tmp, "w") as f:
        json.dump(result, f, indent=2)
        f.write("\n")
    os.replace(tmp, path)
