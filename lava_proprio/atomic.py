"""Atomic file writing: the package's one writer of files a user keeps.

Every file (datasets, checkpoints, ``.net`` files, JSON, Markdown, figures) is
made in a temporary file in the target's own folder, fsync'ed, given the mode a
new file gets under the user's umask (or the mode of the file it replaces; not
``mkstemp``'s 0600), and renamed over the target; the folder is fsync'ed after
the rename. On any exception (KeyboardInterrupt included) the temporary file is
removed and what the user already had is untouched.

The lowest layer of the package: it imports nothing of it.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from pathlib import Path
from typing import Callable

__all__ = ["new_file_mode", "replace_file", "save_figure", "write_json", "write_text"]


def new_file_mode(path=None) -> int:
    """The mode ``path`` keeps if it exists, else the one a new file gets under the umask."""
    if path is not None:
        try:
            return os.stat(path).st_mode & 0o7777
        except FileNotFoundError:
            pass
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def replace_file(path, fill: Callable[[str], None], *, copy_of=None, make_parents: bool = True,
                 suffix: str = ".tmp") -> Path:
    """Write ``path`` atomically: ``fill(tmp)`` writes the content into a temporary path.

    Parameters
    ----------
    path : path-like
        The target file.
    fill : callable
        Called with the temporary file's name (a str); writes the whole content
        there (the file exists, empty, or a byte copy of ``copy_of``).
    copy_of : path-like, optional
        Start from a byte copy of this file (e.g. appending to ``path`` itself).
    make_parents : bool
        Create missing parent folders; with False a missing folder is a
        FileNotFoundError naming it.
    suffix : str
        The temporary file's suffix (writers that choose the format by the
        suffix, e.g. matplotlib, need the target's).
    """
    path = Path(path)
    directory = path.parent if str(path.parent) else Path(".")
    if make_parents:
        directory.mkdir(parents=True, exist_ok=True)
    elif not directory.is_dir():
        raise FileNotFoundError(f"{path}: directory {directory} does not exist")
    mode = new_file_mode(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix, dir=directory)
    os.close(fd)
    try:
        if copy_of is not None:
            shutil.copyfile(copy_of, tmp)
        fill(tmp)
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.chmod(tmp, mode)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    try:  # make the rename itself durable
        dfd = os.open(directory, os.O_RDONLY)
        try:
            os.fsync(dfd)
        finally:
            os.close(dfd)
    except OSError:
        pass
    return path


def write_text(path, text: str, encoding: str = "utf-8") -> Path:
    """Write ``text`` to ``path`` atomically."""
    def fill(tmp):
        with open(tmp, "w", encoding=encoding) as fh:
            fh.write(text)

    return replace_file(path, fill)


def write_json(path, obj, indent: int | None = 1, default=None) -> Path:
    """Write ``obj`` as JSON (and a final newline) to ``path`` atomically."""
    return write_text(path, json.dumps(obj, indent=indent, default=default) + "\n")


def save_figure(fig, path, dpi: int = 110, close: bool = True, **kwargs) -> Path:
    """Save a matplotlib figure to ``path`` atomically (the format from its suffix)."""
    path = Path(path)
    try:
        return replace_file(path, lambda tmp: fig.savefig(tmp, dpi=dpi, format=path.suffix.lstrip(".") or None,
                                                          **kwargs), suffix=path.suffix)
    finally:
        if close:
            import matplotlib.pyplot as plt

            plt.close(fig)
