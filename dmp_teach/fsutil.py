"""Output files that never destroy or clobber: the one way dmp-teach writes a file.

Every output (CSV, JSON, PNG, export) goes through :func:`atomic_output` (or its wrappers
:func:`write_atomic` and :class:`StagedOutputs`):

* the bytes are written to a temporary file **in the same directory** (``.NAME.XXXX``),
  flushed and ``fsync``-ed, then renamed over the target (``os.replace``) and the directory
  is fsynced: the old file is replaced whole or not at all — a full disk, a kill or an error
  half-way leaves the old file (or no file) and removes the temporary one;
* an output path that is a **symbolic link** is refused (dangling links too): dmp-teach never
  writes through a link to a file elsewhere (a link to a pipe or terminal, such as
  ``/dev/stdout``, is a stream: below);
* an existing file without write permission (e.g. mode 0444) is refused unless ``force``;
* a pipe, a socket or a character device (``/dev/stdout``, ``/dev/null``, a terminal) is
  written directly (it streams; there is nothing to replace); a block device is refused;
* a replaced file keeps its permission bits; a new file gets ``0666 & ~umask``, like ``open``.

:class:`StagedOutputs` writes several outputs to their temporary files first and renames them
only when :meth:`StagedOutputs.commit` is called, so that a command can promise "a failed
command writes nothing": it stages its outputs, does its last fallible step (e.g. a library
save), and commits only when everything succeeded.

This module is a leaf: it imports only the standard library and :mod:`dmp_teach.errors`, so
every layer may use it. Errors are :class:`~dmp_teach.errors.OutputNotWritable` with
``param="force"`` where ``force`` would lift the refusal.
"""

from __future__ import annotations

import errno
import os
import stat
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, BinaryIO

from dmp_teach.errors import OutputNotWritable

Writer = Callable[[BinaryIO], Any]
"""A function that writes a whole output to a binary file object."""


def _reason(exc: OSError) -> str:
    if exc.errno in (errno.ENOSPC, errno.EDQUOT):
        return "the disk is full"
    return str(exc.strerror or exc)


def _is_stream(p: Path) -> bool:
    """Whether ``p`` is (or links to) a pipe, a socket or a character device such as a
    terminal, ``/dev/stdout`` or ``/dev/null``: written directly, not replaced."""
    try:
        mode = os.stat(p).st_mode
    except OSError:
        return False
    return stat.S_ISFIFO(mode) or stat.S_ISCHR(mode) or stat.S_ISSOCK(mode)


def check_output_path(
    path: str | os.PathLike[str], *, force: bool = False, what: str = "output file"
) -> Path:
    """Refuse, before any work, an output path dmp-teach must not write.

    Parameters
    ----------
    path : str or path-like
        The output file (``~`` is expanded).
    force : bool
        Replace an existing read-only file (its permission bits are kept).
    what : str
        What the file is, for the messages ("DMP file", "figure", ...).

    Returns
    -------
    Path
        ``path`` with ``~`` expanded.

    Raises
    ------
    OutputNotWritable
        An empty name; a symbolic link (also dangling); a directory; a missing or non-writable
        directory; an existing read-only file without ``force`` (``param="force"``).
    """
    if str(path).strip() == "":
        raise OutputNotWritable(f"the {what} name is empty; give a file name")
    p = Path(path).expanduser()
    if _is_stream(p):  # also /dev/stdout, a link to /proc/self/fd/1
        return p
    if p.is_symlink():
        target = os.readlink(p)
        dangling = "" if p.exists() else ", which does not exist"
        raise OutputNotWritable(
            f"refusing to write {p}: it is a symbolic link (to {target}{dangling}); "
            "dmp-teach does not write through links: give the real path or remove the link"
        )
    if p.is_dir():
        raise OutputNotWritable(f"{p} is a directory; give a file name for the {what}")
    if p.exists() and not p.is_file():
        raise OutputNotWritable(
            f"refusing to write {p}: it is not a regular file (a block device?)"
        )
    parent = p.parent
    if not parent.is_dir():
        raise OutputNotWritable(
            f"cannot write {p}: directory {parent} does not exist (create it first)"
        )
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputNotWritable(f"cannot write {p}: directory {parent} is not writable")
    if p.exists() and not force and not _writable_file(p):
        raise OutputNotWritable(
            f"refusing to replace {p}: the file is read-only; make it writable or choose "
            "another file",
            param="force",
        )
    return p


def _writable_file(p: Path) -> bool:
    """Whether the existing file ``p`` may be replaced without ``force``: it has a write
    permission bit for us (root passes ``os.access`` for every file, so the bits are read)."""
    mode = os.stat(p).st_mode
    if os.geteuid() == 0:
        return bool(mode & (stat.S_IWUSR | stat.S_IWGRP | stat.S_IWOTH))
    return os.access(p, os.W_OK)


def _new_file_mode(p: Path) -> int:
    try:
        return stat.S_IMODE(os.stat(p).st_mode)
    except FileNotFoundError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask


def _fsync_dir(folder: Path) -> None:
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass  # some file systems cannot fsync a directory; the rename itself is atomic
    finally:
        os.close(fd)


@contextmanager
def _temp_beside(p: Path) -> Iterator[tuple[BinaryIO, Path]]:
    """A temporary file beside ``p`` (binary, fsynced and given ``p``'s mode on success,
    removed on any failure)."""
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=p.parent)
    except OSError as exc:
        raise OutputNotWritable(f"cannot write {p}: {_reason(exc)}") from None
    tmp_path = Path(tmp)
    try:
        with os.fdopen(fd, "wb") as fh:
            yield fh, tmp_path
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp_path, _new_file_mode(p))
    except OSError as exc:
        tmp_path.unlink(missing_ok=True)
        kept = " (the old file is unchanged)" if p.exists() else ""
        raise OutputNotWritable(
            f"cannot write {p}: {_reason(exc)}; nothing written{kept}"
        ) from None
    except BaseException:
        tmp_path.unlink(missing_ok=True)
        raise


def _write_temp(p: Path, write: Writer) -> Path:
    """Write a whole output with ``write`` into a fsynced temporary file beside ``p``."""
    with _temp_beside(p) as (fh, tmp):
        write(fh)
    return tmp


def _stream(p: Path, write: Writer) -> None:
    try:
        with open(p, "wb") as fh:
            write(fh)
    except OSError as exc:
        raise OutputNotWritable(f"cannot write {p}: {_reason(exc)}") from None


def _rename(tmp: Path, p: Path) -> None:
    if p.is_symlink():  # appeared since the check: never follow it
        tmp.unlink(missing_ok=True)
        check_output_path(p, force=True)
    try:
        os.replace(tmp, p)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise OutputNotWritable(f"cannot write {p}: {_reason(exc)}") from None
    _fsync_dir(p.parent)


@contextmanager
def atomic_output(path: str | os.PathLike[str], *, force: bool = False) -> Iterator[BinaryIO]:
    """A binary file object whose contents replace ``path`` whole when the block succeeds.

    Checks ``path`` with :func:`check_output_path` first. On an exception in the block (or a
    failed write, e.g. a full disk) the temporary file is removed and ``path`` is unchanged.
    A pipe or device is written directly. Example::

        with atomic_output("fig.png") as fh:
            fig.savefig(fh, format="png")
    """
    p = check_output_path(path, force=force)
    if _is_stream(p):
        with open(p, "wb") as stream:
            yield stream
        return
    with _temp_beside(p) as (fh, tmp):
        yield fh
    _rename(tmp, p)


def _as_writer(data: bytes | str | Writer) -> Writer:
    if isinstance(data, str):
        data = data.encode("utf-8")
    if isinstance(data, bytes):
        payload = data
        return lambda fh: fh.write(payload)
    return data


def write_atomic(
    path: str | os.PathLike[str], data: bytes | str | Writer, *, force: bool = False
) -> Path:
    """Replace ``path`` whole with ``data`` (text is UTF-8; a callable writes to a binary file
    object); see :func:`atomic_output`. Returns the path written."""
    p = check_output_path(path, force=force)
    write = _as_writer(data)
    if _is_stream(p):
        _stream(p, write)
    else:
        _rename(_write_temp(p, write), p)
    return p


class StagedOutputs:
    """Outputs written now and put in place later, all together (``commit``) or not at all.

    Use as a context manager: leaving the block by an exception removes every staged
    temporary file (nothing written); :meth:`commit` renames them over their targets. A pipe
    or device output is kept in memory and written at commit.

    Parameters
    ----------
    force : bool
        Replace existing read-only files.
    """

    def __init__(self, *, force: bool = False) -> None:
        self.force = force
        self._staged: list[tuple[Path, Path | None, Writer]] = []

    def __enter__(self) -> StagedOutputs:
        return self

    def __exit__(self, exc_type: object, exc: object, tb: object) -> None:
        self.discard()

    def add(self, path: str | os.PathLike[str], data: bytes | str | Writer) -> Path:
        """Stage ``data`` for ``path`` (written to its temporary file now; a full disk fails
        here, before anything is in place). Returns the checked path."""
        p = check_output_path(path, force=self.force)
        write = _as_writer(data)
        if any(q == p for q, _, _ in self._staged):
            raise OutputNotWritable(f"{p} is named for two outputs; give each its own file")
        tmp = None if _is_stream(p) else _write_temp(p, write)
        self._staged.append((p, tmp, write))
        return p

    def commit(self) -> list[Path]:
        """Put every staged output in place (in the order staged); returns their paths."""
        done = []
        while self._staged:
            p, tmp, write = self._staged.pop(0)
            if tmp is None:
                _stream(p, write)
            else:
                _rename(tmp, p)
            done.append(p)
        return done

    def discard(self) -> None:
        """Remove every staged temporary file; nothing is written."""
        for _, tmp, _ in self._staged:
            if tmp is not None:
                tmp.unlink(missing_ok=True)
        self._staged.clear()
