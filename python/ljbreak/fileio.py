"""Small files of a run or a sweep: JSON read with a default, and atomic writes."""

import json
import os
from pathlib import Path


def read_json(path, default=None):
    """The parsed JSON file at ``path``, or ``default`` ({} if None) when there is none."""
    path = Path(path)
    if not path.is_file():
        return {} if default is None else default
    return json.loads(path.read_text())


def write_atomic(path, text):
    """Write ``text`` to ``path`` through ``path.tmp``: a reader never sees half a file."""
    tmp = Path(str(path) + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)
