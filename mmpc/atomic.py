"""Atomic output files, and the checks that find a bad output path before any work is done.

Every output of mmpc (recordings, figures, HTML animations) goes through :func:`write_atomically`: into a
temporary file in the target's directory, then :func:`os.replace` over the target (no fsync), so a reader sees
the old file or the new one, never half of one. The temporary, and any parent directory created for it, is
removed on any failure. Every :class:`OSError` on the way (a directory where the file should be, permission
denied, a read-only or full file system, a parent that is a file, ...) becomes one line naming the path and
the cause, ``<path>: cannot write <what>: <cause>``.

:func:`check_writable` makes the same diagnosis up front, before a long simulation. :class:`Outputs` stages
the outputs of one command and renames them into place together at the end, so a failed command leaves no new
file behind and every file that existed before untouched.
"""

from __future__ import annotations

import contextlib
import errno
import os
import secrets
import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path
from types import TracebackType
from typing import BinaryIO, Literal

from mmpc.errors import OutputError, ParameterError

__all__ = ["Outputs", "check_writable", "write_atomically"]

#: Mode of every written file (a temporary file is created 0o600).
FILE_MODE = 0o644
_STAGING_PREFIX = ".mmpc-staging-"


def _error(path: Path, what: str, cause: str) -> OutputError:
    """The one place that builds the error of an unwritable output."""
    return OutputError(f"{path}: cannot write {what}: {cause}")


def _cause(exc: OSError) -> str:
    text = exc.strerror or str(exc) or type(exc).__name__
    return text[:1].lower() + text[1:]


def _nearest_existing(directory: Path) -> tuple[Path, list[Path]]:
    """The nearest ancestor of ``directory`` (itself included) that exists, and the missing ones below it."""
    missing: list[Path] = []
    d = directory
    while not os.path.lexists(d) and d != d.parent:
        missing.append(d)
        d = d.parent
    return d, missing[::-1]


def _make_dirs(directory: Path, target: Path, what: str) -> list[Path]:
    """Create ``directory`` and its missing parents; the directories created, outermost first."""
    base, missing = _nearest_existing(directory)
    if not base.is_dir():
        raise _error(target, what, f"{base} is not a directory")
    created: list[Path] = []
    try:
        for d in missing:
            d.mkdir()
            created.append(d)
    except OSError as exc:
        _remove_dirs(created)
        raise _error(target, what, _cause(exc)) from None
    return created


def _remove_dirs(created: list[Path]) -> None:
    """Remove the directories in ``created`` (outermost first), innermost first, each only if empty."""
    for d in reversed(created):
        with contextlib.suppress(OSError):
            d.rmdir()


def _mkstemp(directory: Path, stem: str, suffix: str, target: Path, what: str) -> str:
    """A new empty temporary file ``.<stem>.XXXXXXXX<suffix>`` in ``directory`` (closed); its name."""
    try:
        fd, tmp = tempfile.mkstemp(dir=directory, prefix=f".{stem[:100]}.", suffix=suffix)  # < NAME_MAX
    except OSError as exc:
        raise _error(target, what, f"{directory} refuses new files ({_cause(exc)})") from None
    os.close(fd)
    return tmp


def write_atomically(path: str | os.PathLike[str], write: Callable[[BinaryIO], object], what: str = "the file") -> int:
    """Write ``path`` through ``write(fh)`` on a temporary file in the same directory, then rename it.

    Args:
        path: the file to write (replaced if it exists); missing parent directories are created.
        write: writes the content to the binary file object it is given.
        what: what the file is, for the error message (``"the recording"``).

    Returns:
        The size of the written file [bytes].

    Raises:
        MmpcError: the file cannot be written (``<path>: cannot write <what>: <cause>``); nothing is left
            behind (no temporary, no new directory) and an existing file is unchanged. Errors raised by
            ``write`` other than :class:`OSError` propagate unchanged, with the same cleanup.
    """
    path = Path(path)
    created = _make_dirs(path.parent, path, what)
    tmp: str | None = None
    done = False
    try:
        if path.is_dir():
            raise IsADirectoryError(errno.EISDIR, os.strerror(errno.EISDIR), str(path))
        tmp = _mkstemp(path.parent, path.name, ".tmp", path, what)
        with open(tmp, "wb") as fh:
            write(fh)
            fh.flush()
            size = os.fstat(fh.fileno()).st_size
        os.chmod(tmp, FILE_MODE)
        os.replace(tmp, path)
        done = True
        return size
    except OutputError:
        raise  # already one line naming the path (an OSError too: not wrapped a second time)
    except OSError as exc:
        raise _error(path, what, _cause(exc)) from None
    finally:
        if not done:
            if tmp is not None:
                with contextlib.suppress(OSError):
                    os.unlink(tmp)
            _remove_dirs(created)


def _probe(directory: Path, target: Path, what: str) -> None:
    """Create and remove a temporary file in ``directory``: the only sure test that it accepts new files."""
    os.unlink(_mkstemp(directory, "mmpc-check", ".tmp", target, what))


def check_writable(path: str | os.PathLike[str], kind: Literal["file", "dir"] = "file", what: str = "the file") -> Path:
    """Check, before any work, that an output ``path`` can be written; nothing is created.

    Args:
        path: the output file (``kind="file"``) or directory (``kind="dir"``).
        kind: a file must not be a directory; a directory must not be a file.
        what: what the output is, for the error message.

    Returns:
        ``path`` as a :class:`~pathlib.Path`.

    Raises:
        MmpcError: ``<path>: cannot write <what>: <cause>`` when the path is a directory (a file is wanted)
            or a file (a directory is wanted), when an existing ancestor is a file, or when the nearest
            existing directory refuses a new file (permission denied, read-only file system, ...).
        ParameterError: ``kind`` is neither ``"file"`` nor ``"dir"``.
    """
    if kind not in ("file", "dir"):
        raise ParameterError(f"check_writable kind {kind!r}: expected 'file' or 'dir'")
    p = Path(path)
    try:
        if kind == "file" and p.is_dir():
            raise _error(p, what, "is a directory")
        if kind == "dir" and os.path.lexists(p) and not p.is_dir():
            raise _error(p, what, "not a directory")
        base, _ = _nearest_existing(p if kind == "dir" else p.parent)
        if not base.is_dir():
            raise _error(p, what, f"{base} is not a directory")
        _probe(base, p, what)
    except OutputError:
        raise  # already one line naming the path (an OSError too: not wrapped a second time)
    except OSError as exc:
        raise _error(p, what, _cause(exc)) from None
    return p


def _backup(path: Path) -> Path:
    """A hidden second name (a hard link, else a copy) of the existing file ``path``, to restore it from."""
    backup = path.parent / f".{path.name[:100]}.{secrets.token_hex(4)}.bak"
    try:
        os.link(path, backup, follow_symlinks=False)
    except OSError:
        shutil.copy2(path, backup, follow_symlinks=False)
    return backup


class Outputs:
    """The outputs of one command: staged, then renamed into place together by :meth:`commit`.

    ``with Outputs() as out:`` ``tmp = out.file(path, what)`` (write ``tmp``), ``d = out.directory(path,
    what)`` (write files into ``d``), then ``out.commit()``. Leaving the block without a commit (an error,
    Ctrl-C) removes every staged file and every directory the block created; existing files are untouched
    until the commit, which only renames (and undoes its renames should one fail).
    """

    def __init__(self) -> None:
        self._files: list[tuple[Path, Path, str]] = []  # (staged file, final file, what)
        self._dirs: list[tuple[Path, Path, str]] = []  # (staging directory, final directory, what)
        self._created: list[Path] = []  # directories created, outermost first
        self._done = False

    def __enter__(self) -> Outputs:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        if not self._done:
            self.discard()

    def file(self, path: str | os.PathLike[str], what: str = "the file") -> Path:
        """A staged file for the output file ``path`` (same directory, same suffix); commit renames it."""
        final = check_writable(path, "file", what)
        self._created += _make_dirs(final.parent, final, what)
        tmp = _mkstemp(final.parent, final.stem, f".tmp{final.suffix}", final, what)
        self._files.append((Path(tmp), final, what))
        return Path(tmp)

    def directory(self, path: str | os.PathLike[str], what: str = "the files") -> Path:
        """A staging directory for the output directory ``path``; commit moves the files written into it."""
        final = check_writable(path, "dir", what)
        self._created += _make_dirs(final, final, what)
        try:
            staging = Path(tempfile.mkdtemp(dir=final, prefix=_STAGING_PREFIX))
        except OSError as exc:
            raise _error(final, what, _cause(exc)) from None
        self._dirs.append((staging, final, what))
        return staging

    def final(self, staged: str | os.PathLike[str]) -> Path:
        """The path the staged file ``staged`` has after the commit."""
        staged = Path(staged)
        for tmp, final, _ in self._files:
            if staged == tmp:
                return final
        for staging, final, _ in self._dirs:
            if staged.is_relative_to(staging):
                return final / staged.relative_to(staging)
        raise ParameterError(f"{staged}: not a staged output")

    def _moves(self) -> list[tuple[Path, Path, str]]:
        moves = list(self._files)
        for staging, final, what in self._dirs:
            moves += [(f, final / f.relative_to(staging), what) for f in sorted(staging.rglob("*")) if f.is_file()]
        return moves

    def commit(self) -> list[Path]:
        """Rename every staged file into place; returns the final paths.

        A file replaced is first hard-linked (else copied) to a hidden backup, so that should a later rename
        fail, every file already moved is undone: new ones removed, replaced ones restored.

        Raises:
            MmpcError: a rename failed (the destination is a directory, ...); nothing has changed.
        """
        moves = self._moves()
        done: list[tuple[Path, Path | None]] = []  # (destination, backup of the file it held, None if new)
        try:
            for src, dst, what in moves:
                try:
                    self._created += _make_dirs(dst.parent, dst, what)
                    if dst.is_dir():
                        raise IsADirectoryError(errno.EISDIR, os.strerror(errno.EISDIR), str(dst))
                    backup = _backup(dst) if os.path.lexists(dst) else None
                    done.append((dst, backup))
                    os.replace(src, dst)
                except OSError as exc:
                    raise _error(dst, what, _cause(exc)) from None
        except BaseException:
            for dst, backup in reversed(done):
                with contextlib.suppress(OSError):
                    if backup is None:
                        dst.unlink()
                    else:
                        os.replace(backup, dst)
            raise
        self._done = True
        for _, backup in done:
            if backup is not None:
                with contextlib.suppress(OSError):
                    backup.unlink()
        for staging, _, _ in self._dirs:
            shutil.rmtree(staging, ignore_errors=True)
        return [dst for _, dst, _ in moves]

    def discard(self) -> None:
        """Remove every staged file and staging directory, and the directories created for them."""
        self._done = True
        for tmp, _, _ in self._files:
            with contextlib.suppress(OSError):
                tmp.unlink()
        for staging, _, _ in self._dirs:
            shutil.rmtree(staging, ignore_errors=True)
        _remove_dirs(self._created)
