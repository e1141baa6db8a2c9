"""Checking where a command will write, before it does any work.

A long job (recording a trial, encoding a dataset, simulating, exporting) must not
end in a failed write: :func:`check_output` tries the target's folder the way the
atomic writers will use it (a temporary file beside the target) and fails at once,
naming the path, when that cannot work.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

__all__ = ["check_output"]


def check_output(path, option: str = "--out") -> Path:
    """Raise an OSError naming ``path`` unless a file can be written there atomically.

    Parameters
    ----------
    path : str or Path
        The file a command will create or replace.
    option : str
        How the user gave it, for the message (``--out``, ``FILE``).

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    FileNotFoundError
        Its folder does not exist.
    NotADirectoryError
        Something in the way of its folder is a file.
    IsADirectoryError
        ``path`` is a folder.
    PermissionError
        The folder does not let this user create files.
    """
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    if path.is_dir():
        raise IsADirectoryError(f"{option} {path}: is a folder, not a file")
    for up in [folder, *folder.parents]:
        if up.exists():
            if not up.is_dir():
                raise NotADirectoryError(f"{option} {path}: {up} is not a folder")
            break
    if not folder.is_dir():
        raise FileNotFoundError(f"{option} {path}: folder {folder} does not exist")
    try:  # the real test (a permission check would be wrong for root and on read-only mounts)
        fd, probe = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".probe.tmp", dir=folder)
    except OSError as exc:
        raise PermissionError(f"{option} {path}: cannot write in folder {folder} ({exc.strerror})") from None
    os.close(fd)
    os.unlink(probe)
    if path.exists() and not os.access(path, os.R_OK):
        raise PermissionError(f"{option} {path}: exists and cannot be read")
    return path
