"""Output folders checked before any work, and result files written whole or not at all."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from dlcc.errors import DlccError


def _read_umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


#: The process's umask, read once at import (setting it to read it is not thread-safe).
_UMASK = _read_umask()


def write_text_atomic(path: Path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` through a temporary file in the same folder and a rename.

    A reader, or an interrupted run, sees either the previous file or the complete new one, never a
    half-written one (``os.replace`` is atomic on POSIX and Windows within one file system).
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as f:
            f.write(text)
        os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp makes the file owner-only; a result file is as open() makes it
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


#: The folders :func:`output_folder` created during the commands running, each after its parent
#: (:func:`no_empty_output_folders_on_failure`).
_created_folders: list[Path] = []


def output_folder(path: Path, option: str = "--out") -> Path:
    """Create the output folder ``path`` (and its parents) before any work, or fail with one clear message.

    The folders it creates are remembered, so that a command that then fails can take back the ones it left
    empty (:func:`no_empty_output_folders_on_failure`).

    ``option`` is the command-line option that named it (for the message).

    Raises
    ------
    DlccError
        If ``path`` is a file, cannot be created, or cannot be written into.
    """
    if path.exists() and not path.is_dir():
        raise DlccError(f"output folder {str(path)!r} is a file, not a folder: choose another {option}")
    missing = [p for p in (path, *path.parents) if not p.exists()]
    try:
        try:
            path.mkdir(parents=True, exist_ok=True)
        finally:  # the parents a failed mkdir made are taken back too
            _created_folders.extend(p for p in reversed(missing) if p.is_dir())
        probe = path / ".dlcc-write-check"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as err:
        raise DlccError(f"cannot write into the output folder {str(path)!r}: {err.strerror}") from None
    return path


@contextmanager
def no_empty_output_folders_on_failure() -> Iterator[None]:
    """Run a command; if it raises, remove the folders :func:`output_folder` created during it that are still
    empty (deepest first), so that a command that failed before writing leaves none behind. A folder with any
    file in it (a run log marked failed, say) is kept."""
    start = len(_created_folders)
    try:
        yield
    except BaseException:
        for folder in reversed(_created_folders[start:]):
            try:
                folder.rmdir()  # only ever removes an empty folder
            except OSError:  # not empty, or gone
                pass
        raise
    finally:
        del _created_folders[start:]


#: The kinds of file the commands write into an output folder (results, logs, figures, tables).
_OUTPUT_SUFFIXES = (".json", ".mcap", ".png", ".csv")


def output_files(folder: Path) -> set[str]:
    """Names of the files of the kinds the commands write (:data:`_OUTPUT_SUFFIXES`) in ``folder``."""
    return {p.name for p in Path(folder).iterdir() if p.is_file() and p.suffix in _OUTPUT_SUFFIXES}


def stale_outputs_note(folder: Path, before: set[str], written: list[Path]) -> str:
    """A note naming the output files ``folder`` held before a command (``before``) that it did not write, so that
    a reader does not take them for its own (a case-1 log beside a case-3 result); empty if there are none."""
    left = sorted(before - {Path(p).name for p in written})
    if not left:
        return ""
    shown = ", ".join(left[:6]) + (f" and {len(left) - 6} more" if len(left) > 6 else "")
    return f"note: {folder} also holds {shown}, which this run did not write (an earlier run's?)"
