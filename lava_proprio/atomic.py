"""Atomic file writing: the package's one writer of files a user keeps.

Every file (datasets, checkpoints, ``.net`` files, JSON, Markdown, figures) is
made in a temporary file in the target's own folder, fsync'ed, given the mode a
new file gets under the user's umask (or the mode of the file it replaces; not
``mkstemp``'s 0600), and renamed over the target; the folder is fsync'ed after
the rename. On any exception the temporary file is removed and what the user
already had is untouched. A Ctrl-C that arrives while a file is being written is
held until the write is complete (the file renamed into place), then raised: a
write that has begun ends with a whole file, never half of one. A writer killed
outright (SIGKILL, power loss) cannot remove its temporary file; the name carries
the writer's process id, and the next write of the same target removes those
whose process is gone (and those of older versions, without a process id, once
they are an hour old).

:func:`check_output` tries a target's folder before a command starts its work.

The lowest layer of the package: it imports nothing of it.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import tempfile
import threading
import time
from pathlib import Path
from typing import Callable

__all__ = ["check_output", "new_file_mode", "remove_stale_temporaries", "replace_file", "save_figure",
           "write_json", "write_text"]

#: A temporary file without a process id in its name (an older version's) is stale after this long.
STALE_TEMP_S = 3600.0


def check_output(path, option: str | None = None, make_parents: bool = False) -> Path:
    """Raise an OSError naming ``path`` unless :func:`replace_file` can write it.

    Called by every command before its work starts, so that a recorded trial, an
    encoding or a simulation never ends in a failed write. It tries what the
    writer will do: create a temporary file in the target's folder.

    Parameters
    ----------
    path : path-like
        The file a command will create or replace.
    option : str, optional
        The command-line option that named it, for the message (``--out``).
    make_parents : bool
        The writer will create missing folders (``replace_file``'s default): then
        the nearest existing one must take them.

    Raises
    ------
    FileNotFoundError
        Its folder does not exist.
    NotADirectoryError
        A file is in the way of its folder.
    IsADirectoryError
        ``path`` is a folder.
    PermissionError
        The folder does not let this user create files (a real try: a permission
        check would be wrong for root and on read-only mounts).
    """
    path = Path(path)
    name = f"{option} {path}" if option else str(path)
    folder = path.parent if str(path.parent) else Path(".")
    if path.is_dir():
        raise IsADirectoryError(f"{name}: is a folder, not a file")
    existing = folder
    for up in [folder, *folder.parents]:
        if up.exists():
            if not up.is_dir():
                raise NotADirectoryError(f"{name}: {up} is not a folder")
            existing = up
            break
    if not folder.is_dir() and not make_parents:
        raise FileNotFoundError(f"{name}: folder {folder} does not exist")
    try:
        fd, probe = tempfile.mkstemp(prefix=f".{path.name}.{os.getpid()}.", suffix=".probe", dir=existing)
    except OSError as exc:
        raise PermissionError(f"{name}: cannot write in folder {existing} ({exc.strerror})") from None
    os.close(fd)
    os.unlink(probe)
    return path


@contextlib.contextmanager
def interrupts_held():
    """Hold Ctrl-C (SIGINT) while the body runs, then raise KeyboardInterrupt if one came.

    Only where Python's own handler is installed, in the main thread: a caller
    that handles SIGINT itself (or ignores it) keeps its handling. Processes
    forked in the body inherit a handler that does nothing (Lava's processes
    leave Ctrl-C to the process that runs the graph, which stops them all).
    """
    if (threading.current_thread() is not threading.main_thread()
            or signal.getsignal(signal.SIGINT) is not signal.default_int_handler):
        yield
        return
    owner, caught = os.getpid(), []

    def held(signum, frame):
        # A terminal sends Ctrl-C to the whole process group: a forked child gets it too
        if os.getpid() == owner:
            caught.append(signum)

    signal.signal(signal.SIGINT, held)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    if caught:
        raise KeyboardInterrupt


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
    remove_stale_temporaries(path, suffix)
    with interrupts_held():
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.{os.getpid()}.", suffix=suffix, dir=directory)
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


def _process_gone(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    except PermissionError:  # alive, someone else's
        return False
    return False


def remove_stale_temporaries(path, suffix: str = ".tmp") -> list[Path]:
    """Remove the temporary files of ``path`` left by writers that were killed.

    A temporary file is ``.<name>.<pid>.<random><suffix>`` beside ``path``; it is
    stale once process ``pid`` no longer runs (a live writer's file is kept). One
    without a process id (``.<name>.<random><suffix>``, older versions) is stale
    after ``STALE_TEMP_S``.
    """
    path = Path(path)
    directory = path.parent if str(path.parent) else Path(".")
    head = f".{path.name}."
    removed = []
    try:
        names = os.listdir(directory)
    except FileNotFoundError:
        return removed
    for name in names:
        if not (name.startswith(head) and name.endswith(suffix)):
            continue
        pid, _, rest = name[len(head): len(name) - len(suffix)].partition(".")
        if pid.isdigit() and rest:
            if int(pid) == os.getpid() or not _process_gone(int(pid)):
                continue
        else:
            try:
                if time.time() - os.stat(directory / name).st_mtime <= STALE_TEMP_S:
                    continue
            except FileNotFoundError:
                continue
        try:
            os.unlink(directory / name)
            removed.append(directory / name)
        except FileNotFoundError:
            pass
    return removed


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
