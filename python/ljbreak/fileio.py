"""Small files of a run or a sweep: JSON read with a default, and atomic writes."""

import json
import os
from pathlib import Path

from .errors import LJBreakInputError

_RAISE = object()


def read_json(path, default=None, corrupt=_RAISE):
    """The parsed JSON file at ``path``.

    Parameters
    ----------
    path : str or os.PathLike
    default
        Returned when there is no file ({} if None).
    corrupt
        Returned when the file is unreadable or not JSON; by default that
        raises.

    Raises
    ------
    LJBreakInputError
        A damaged file (naming it), unless ``corrupt`` is given.
    """
    path = Path(path)
    if not path.is_file():
        return {} if default is None else default
    try:
        return json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, ValueError) as err:
        if corrupt is not _RAISE:
            return corrupt
        raise LJBreakInputError(f"{path}: damaged or unreadable JSON file ({err}); "
                                f"delete it or restore it") from None


def write_atomic(path, text):
    """Write ``text`` to ``path`` through ``path.tmp``: a reader never sees half a file.

    On failure (a full disk, no permission) the partial ``.tmp`` is removed
    and the ``OSError`` raised names ``path``; an existing ``path`` is untouched.
    """
    tmp = Path(str(path) + ".tmp")
    try:
        tmp.write_text(text)
        os.replace(tmp, path)
    except OSError as err:
        tmp.unlink(missing_ok=True)
        raise OSError(err.errno, err.strerror, str(path)) from None
