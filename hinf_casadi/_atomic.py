"""Atomic file writes: a temporary file in the target's folder, fsync, rename (private).

A writer killed at any moment leaves either the old target or the new one,
never a partial target (possibly a stale hidden ``.<name>.*.tmp`` file). Used
by the design archive and every exporter.
"""

from __future__ import annotations

import errno
import os
import tempfile
from collections.abc import Callable

__all__ = ["atomic_write", "check_target"]

# Test hook: called as _test_hook(stage, temp_path) with stage "partial" (mid-write, the
# temporary file is incomplete; the writer calls it) and "written" (complete, fsync'ed,
# not yet renamed). None in normal use.
_test_hook = None


def call_hook(stage: str, tmp: str) -> None:
    """Give the test hook a chance to interrupt the write at ``stage``."""
    if _test_hook is not None:
        _test_hook(stage, tmp)


def _fsync_path(path: str, directory: bool = False) -> None:
    flags = os.O_RDONLY | (getattr(os, "O_DIRECTORY", 0) if directory else 0)
    try:
        fd = os.open(path, flags)
    except OSError:
        if directory:  # some platforms cannot open directories; the rename is still atomic
            return
        raise
    try:
        os.fsync(fd)
    except OSError:
        if not directory:
            raise
    finally:
        os.close(fd)


def _default_mode(target: str) -> int:
    try:
        return os.stat(target).st_mode & 0o7777
    except OSError:
        mask = os.umask(0)
        os.umask(mask)
        return 0o666 & ~mask


def check_target(path, overwrite: bool, error: type[OSError] = OSError,
                 exists_error: type[OSError] = FileExistsError) -> str:
    """Absolute target path after the checks every writer makes before any work.

    Raises ``error`` (an OSError subclass) when the folder is missing or the
    target is a folder, ``exists_error`` when it exists and ``overwrite`` is False.
    """
    target = os.path.abspath(os.fspath(path))
    directory = os.path.dirname(target)
    if not os.path.isdir(directory):
        raise error(errno.ENOENT, f"directory {directory!r} does not exist", target)
    if os.path.isdir(target):
        raise error(errno.EISDIR, "target is a directory", target)
    if os.path.lexists(target) and not overwrite:
        raise exists_error(errno.EEXIST, "file exists; pass overwrite=True to replace it",
                           target)
    return target


def atomic_write(path, write: Callable[[str], None], *, overwrite: bool = False,
                 error: type[OSError] = OSError,
                 exists_error: type[OSError] = FileExistsError) -> str:
    """Write a file atomically: ``write(tmp_path)`` fills a temporary file, then it is renamed.

    Parameters
    ----------
    path : str or os.PathLike
        Target file; its folder must exist.
    write : callable
        ``write(tmp)`` writes the whole content to the path ``tmp``. Any exception
        it raises removes the temporary file and propagates; the target is untouched.
    overwrite : bool
        Replace an existing target (``os.replace``); otherwise publish with a hard
        link that fails if the target appeared meanwhile.
    error, exists_error : type
        OSError subclasses raised for a missing folder / a folder target, and for an
        existing target.

    Returns
    -------
    str
        The absolute path written.
    """
    target = check_target(path, overwrite, error, exists_error)
    directory = os.path.dirname(target)
    mode = _default_mode(target)
    fd, tmp = tempfile.mkstemp(prefix=f".{os.path.basename(target)}.", suffix=".tmp",
                               dir=directory)
    os.close(fd)
    try:
        write(tmp)
        os.chmod(tmp, mode)
        _fsync_path(tmp)
        call_hook("written", tmp)
        if overwrite:
            os.replace(tmp, target)
        else:
            _link_no_clobber(tmp, target, exists_error)
        _fsync_path(directory, directory=True)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    return target


def _link_no_clobber(tmp: str, target: str, exists_error) -> None:
    """Publish ``tmp`` as ``target`` atomically, failing if ``target`` appeared meanwhile."""
    try:
        os.link(tmp, target)
    except FileExistsError:
        raise exists_error(errno.EEXIST, "file exists; pass overwrite=True to replace it",
                           target) from None
    except OSError:
        # Hard links unsupported (some network/FAT filesystems): check, then rename.
        if os.path.lexists(target):
            raise exists_error(errno.EEXIST, "file exists; pass overwrite=True to replace it",
                               target) from None
        os.replace(tmp, target)
        return
    os.unlink(tmp)
