"""Output files that are checked before any work and never left half written.

Every command checks each output path before it simulates anything
(:func:`check_output_file`, :func:`check_output_dir`): a directory where a file is wanted,
a missing parent folder, a folder that cannot be written (read-only, ``/proc``, a full
disk's metadata) is one :class:`ValueError` naming the option the user typed, so the command
exits with status 2 and nothing runs.

Then everything is written to a temporary name beside its target and renamed over it only at
the end (:class:`Outputs`, :func:`replacing`, :func:`write_text`). A rename within a folder is
atomic on POSIX file systems, so at any moment the target is either the old file, whole, or
the new one, whole: a full disk, Ctrl-C or a crash while writing leaves the existing file
as it was.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path
from typing import Iterator

__all__ = ["check_output_file", "check_output_dir", "temporary_beside", "replacing",
           "write_text", "flush_recording", "close_recording", "Outputs"]


def _label(option: str | None, path: Path) -> str:
    return f"{option} {str(path)!r}" if option else repr(str(path))


def _probe_folder(folder: Path, label: str) -> None:
    """Create and remove a file in ``folder``: the only check that sees a read-only mount,
    ``/proc`` or a full disk, whoever the user is (root passes every permission bit)."""
    try:
        fd, name = tempfile.mkstemp(prefix=".armftc-probe-", dir=folder)
    except OSError as exc:
        raise ValueError(f"{label}: cannot write in folder {str(folder)!r}: "
                         f"{exc.strerror or exc}") from None
    os.close(fd)
    os.unlink(name)


def check_output_file(path: str | os.PathLike, option: str | None = None, *,
                      suffix: str | None = None) -> Path:
    """``path`` as a file that can be written: not a directory, in an existing folder that
    accepts new files (the file itself is replaced by a rename, so its own permission bits
    do not matter). ``suffix`` (".rrd") is required when given. Returns the path; raises
    ValueError, one line naming ``option``, otherwise."""
    if path is None or str(path) == "":
        raise ValueError(f"{option or 'output'}: expected a file name, got nothing")
    p = Path(path)
    label = _label(option, p)
    if suffix is not None and p.suffix.lower() != suffix:
        raise ValueError(f"{label}: expected a file name ending in {suffix}")
    if p.is_dir():
        raise ValueError(f"{label} is a directory; expected a file name")
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.exists():
        raise ValueError(f"{label}: folder {str(parent)!r} does not exist")
    if not parent.is_dir():
        raise ValueError(f"{label}: {str(parent)!r} is not a folder")
    _probe_folder(parent, label)
    return p


def check_output_dir(path: str | os.PathLike, option: str | None = None) -> Path:
    """``path`` as a folder to write into: an existing, writable folder, or a new one whose
    parent exists and is writable (it is created later, when there is something to write).
    Returns the path; raises ValueError, one line naming ``option``, otherwise."""
    if path is None or str(path) == "":
        raise ValueError(f"{option or 'output'}: expected a folder name, got nothing")
    p = Path(path)
    label = _label(option, p)
    if p.exists():
        if not p.is_dir():
            raise ValueError(f"{label} is a file; expected a folder")
        _probe_folder(p, label)
        return p
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise ValueError(f"{label}: folder {str(parent)!r} does not exist")
    _probe_folder(parent, label)
    return p


def temporary_beside(target: str | os.PathLike) -> Path:
    """A fresh, unused name in ``target``'s folder, hidden, with ``target``'s suffix kept
    (libraries pick the format from it): ``.helix.<pid>-<n>.tmp.rrd``."""
    t = Path(target)
    fd, name = tempfile.mkstemp(prefix=f".{t.stem}.{os.getpid()}-", suffix=f".tmp{t.suffix}",
                                dir=t.parent if str(t.parent) else ".")
    try:
        # mkstemp makes it private (0600); the finished file gets the mode a plain write
        # would give it: the existing file's, or the umask's
        os.fchmod(fd, _mode_for(t))
    finally:
        os.close(fd)
    return Path(name)


def _mode_for(target: Path) -> int:
    try:
        return target.stat().st_mode & 0o7777
    except OSError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask


def _sync(path: Path) -> None:
    """Flush a finished file to the disk before it replaces the old one (else a power cut
    right after the rename can leave an empty file under the old name)."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _remove(path: Path) -> None:
    with contextlib.suppress(FileNotFoundError):
        os.unlink(path)


@contextlib.contextmanager
def replacing(target: str | os.PathLike) -> Iterator[Path]:
    """``with replacing("a.json") as tmp: write tmp``: renamed over the target when the block
    ends normally, removed when it raises (KeyboardInterrupt included); the target is
    untouched until then."""
    with Outputs() as out:
        yield out.add(target)


def write_text(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` to ``path`` through a temporary file and a rename."""
    with replacing(path) as tmp:
        tmp.write_text(text)
    return Path(path)


def flush_recording(rec, target: str | os.PathLike | None = None) -> None:
    """Flush a Rerun recording stream. Rerun's file writer reports a failed write (a full
    disk) only when flushed, as a RuntimeError: here it is an OSError naming ``target``, so
    the caller leaves the old file in place and the command says so in one line."""
    try:
        rec.flush()
    except RuntimeError as exc:
        raise OSError(f"writing {target or 'the recording'} failed: {exc}"
                      f"{_why(target)}") from None


def close_recording(rec, target: str | os.PathLike | None = None) -> None:
    """:func:`flush_recording`, then close the stream."""
    flush_recording(rec, target)
    rec.disconnect()


def _why(target) -> str:
    """What Rerun's message leaves out: that the disk is full, when it is."""
    try:
        st = os.statvfs(Path(target).parent if target else ".")
    except (OSError, TypeError):
        return ""
    return " (no space left on the disk)" if st.f_bavail * st.f_frsize < 1 << 16 else ""


class Outputs:
    """A set of output files written together: :meth:`add` gives each target a temporary
    name beside it; :meth:`commit` renames them all into place; :meth:`abort` removes them
    (or keeps one under another name, e.g. a partial recording). As a context manager it
    commits when the block ends normally and aborts when it raises.

    A temporary file that is empty when committed was never written (a writer that failed
    before its first byte): it does not replace its target.
    """

    def __init__(self):
        self._tmp: dict[Path, Path] = {}
        self._done = False
        #: the targets :meth:`commit` put in place
        self.written: list[Path] = []

    def add(self, target: str | os.PathLike) -> Path:
        target = Path(target)
        if target in self._tmp:
            return self._tmp[target]
        self._tmp[target] = tmp = temporary_beside(target)
        return tmp

    def commit(self) -> list[Path]:
        """Rename every written temporary file over its target; returns the targets."""
        written = []
        for target, tmp in self._tmp.items():
            if tmp.exists() and tmp.stat().st_size > 0:
                _sync(tmp)
                os.replace(tmp, target)
                written.append(target)
            else:
                _remove(tmp)
        self._tmp.clear()
        self._done = True
        self.written = written
        return written

    def abort(self, keep: dict | None = None) -> dict[Path, Path]:
        """Remove every temporary file, except those of the targets in ``keep``
        (target -> another name), which are renamed there when they hold anything. Returns
        what was kept, target -> where."""
        kept = {}
        keep = {Path(k): Path(v) for k, v in (keep or {}).items()}
        for target, tmp in self._tmp.items():
            if target in keep and tmp.exists() and tmp.stat().st_size > 0:
                try:
                    os.replace(tmp, keep[target])
                    kept[target] = keep[target]
                    continue
                except OSError:
                    pass
            _remove(tmp)
        self._tmp.clear()
        self._done = True
        return kept

    def __enter__(self) -> "Outputs":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if self._done:
            return
        if exc_type is None:
            self.commit()
        else:
            self.abort()
