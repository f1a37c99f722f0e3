"""Output files written whole or not at all.

Every file mgtool writes (``--json``, ``--plot``, ``--save-params``, a
sweep's records and dataset, the report's pages) is written to a temporary
file in the same folder and moved over its name with :func:`os.replace`:
a reader, or a run that is killed or fails midway, sees the previous file
or the new one, never a mixture or a truncated file.  A folder of several
files (the paper report) is built beside its final place and its entries
moved in at the end (:func:`staged_folder`), so it never mixes two runs.

The paths written by this process are remembered (:func:`written`), so a
command that fails can say which of its outputs it wrote and which it did
not.
"""
from __future__ import annotations

import contextlib
import os
import shutil
import signal
import stat
import tempfile
import threading
from pathlib import Path

from .workers import pid_alive

#: the paths replaced (an ordered set; a sweep's per-point records are not kept here)
_WRITTEN: dict[str, None] = {}
_UMASK_LOCK = threading.Lock()


def written() -> list[str]:
    """The paths (as given) replaced by this process so far, oldest first."""
    return list(_WRITTEN)  # the keys, oldest first


def forget_written() -> None:
    """Start the record of :func:`written` afresh (one command of the CLI)."""
    _WRITTEN.clear()


def _mode_for(path: Path) -> int:
    """The permission bits of the file being replaced, else what a plain
    ``open(path, "w")`` would give (0666 less the umask); ``mkstemp`` makes 0600."""
    try:
        return os.stat(path).st_mode & 0o7777
    except OSError:
        with _UMASK_LOCK:
            mask = os.umask(0)
            os.umask(mask)
        return 0o666 & ~mask


def _remove(tmp: str) -> None:
    try:
        os.unlink(tmp)
    except FileNotFoundError:
        pass


@contextlib.contextmanager
def replacing(path, remember: bool = True):
    """A temporary path beside ``path`` (same folder, same suffix, so a
    writer that reads the file type off the name still can); when the block
    ends normally the file is flushed to disk and moved over ``path``; when
    it raises (or is interrupted) the temporary file is removed and ``path``
    is left as it was (``remember``: list ``path`` in :func:`written`).  A
    symbolic link stays a link (its target is replaced); a path that is not
    a regular file (a device such as ``/dev/stdout``, a FIFO) is yielded as
    it is and written in place."""
    given = path
    path = Path(path)
    try:
        st = os.stat(path)  # through a symbolic link
    except OSError:
        st = None
    if st is not None and not stat.S_ISREG(st.st_mode):
        # a device or a pipe (/dev/stdout, /dev/full, a FIFO): there is no file
        # to swap (and replacing the node would destroy it): written in place
        yield str(path)
        if remember:
            _WRITTEN[str(given)] = None
        return
    if path.is_symlink():  # the link stays, its target is replaced
        path = Path(os.path.realpath(path))
    folder = path.parent if str(path.parent) else Path(".")
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=f".part{path.suffix}", dir=folder)
    os.close(fd)
    try:
        yield tmp
        fd = os.open(tmp, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
        os.chmod(tmp, _mode_for(path))
        os.replace(tmp, path)
    except BaseException:
        _remove(tmp)
        raise
    if remember:
        _WRITTEN[str(given)] = None


def write_bytes(path, data: bytes, remember: bool = True) -> None:
    """Write ``data`` to ``path`` atomically (``remember``: list it in :func:`written`)."""
    with replacing(path, remember) as tmp:
        with open(tmp, "wb") as f:
            f.write(data)


def write_text(path, text: str, encoding: str = "utf-8") -> None:
    """Write ``text`` to ``path`` atomically."""
    write_bytes(path, text.encode(encoding))


def save_figure(fig, path, **kw) -> None:
    """``fig.savefig(path, **kw)`` atomically (the file type from the
    name's suffix, as savefig reads it, unless ``format=`` is given)."""
    if not isinstance(path, (str, os.PathLike)):  # a file object: the caller's to manage
        fig.savefig(path, **kw)
        return
    fmt = kw.pop("format", None) or Path(path).suffix.lstrip(".") or None
    with replacing(path) as tmp:
        fig.savefig(tmp, format=fmt, **kw)


# ------------------------------------------------------------------ a folder of files
STAGE_PREFIX = ".mgtool-staging-"


def _clear_stale(folder: Path) -> None:
    """Staging folders left in ``folder`` by processes that have ended
    (killed before they could remove their own)."""
    for d in folder.glob(STAGE_PREFIX + "*"):
        pid = d.name[len(STAGE_PREFIX):].split("-", 1)[0]
        if pid.isdigit() and not pid_alive(int(pid)):
            shutil.rmtree(d, ignore_errors=True)


class Staging:
    """What :func:`staged_folder` yields: ``path``, the staging folder, and
    ``swapped``, whether its entries have been moved into place."""

    def __init__(self, path: Path):
        self.path, self.swapped = path, False


@contextlib.contextmanager
def staged_folder(out):
    """Build the files of the folder ``out`` in a hidden staging folder
    inside it (``out/.mgtool-staging-PID-XXXX``: the same file system, and
    ``out`` is where the user said files may be written); yields a
    :class:`Staging` (its ``path``).  When the block ends normally each
    top-level entry the block made is moved into ``out`` over the entry of the same name (the
    previous run's report, figures/, data/ ... as wholes), with Ctrl-C and
    SIGTERM held back for those few renames, and the previous entries are
    deleted; other files in ``out`` are not touched.  When the block raises
    the staging folder is deleted and ``out`` is as it was."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    _clear_stale(out)
    stage = Path(tempfile.mkdtemp(prefix=f"{STAGE_PREFIX}{os.getpid()}-", dir=out))
    st, trash = Staging(stage), None
    try:
        yield st
        trash = Path(tempfile.mkdtemp(prefix=f"{STAGE_PREFIX}{os.getpid()}-old-", dir=out))
        held = threading.current_thread() is threading.main_thread()
        if held:
            old_mask = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
        try:
            for entry in sorted(stage.iterdir()):
                dest = out / entry.name
                if dest.is_symlink() or dest.exists():
                    os.replace(dest, trash / entry.name)
                os.replace(entry, dest)
            st.swapped = True
            _WRITTEN[str(out)] = None
        finally:
            if held:
                signal.pthread_sigmask(signal.SIG_SETMASK, old_mask)
    finally:
        for d in (stage, trash):
            if d is not None:
                shutil.rmtree(d, ignore_errors=True)
