"""Files written whole or not at all.

Every result file (run recordings, summaries, figures, cache entries) is written to a
temporary file in its own folder and renamed into place, so that a reader, a resumed
batch or a killed process never sees a partial file. The file then gets the mode a plain
``open()`` would give it (0644 under the usual umask), not the 0600 of a temporary file.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from floatover_fmu.errors import FloatoverError


class OutputError(FloatoverError, ValueError):
    """An output path that cannot be written (said before any work is done)."""


def check_writable(path, option: str, *, folder: bool) -> None:
    """OutputError now, not after a run, when ``path`` cannot be written: a file name that
    is a folder (or a folder name that is a file), a parent that is a file, or no write
    permission where it would be created. ``option`` names it in the message."""
    path = Path(path)
    if folder and path.exists() and not path.is_dir():
        raise OutputError(f"{option} {path}: is a file; expected a folder")
    if not folder and path.is_dir():
        raise OutputError(f"{option} {path}: is a folder; expected a file name")
    probe = path if folder else path.parent
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir():
        raise OutputError(f"{option} {path}: {probe} is a file, so {path} cannot be created")
    if not os.access(probe, os.W_OK | os.X_OK):
        raise OutputError(f"{option} {path}: {probe} is not writable")


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


_MODE = 0o666 & ~_umask()


def atomic_write(path, write) -> Path:
    """Call ``write(tmp)`` with a temporary path beside ``path``, then rename it onto ``path``.

    The temporary file is removed when ``write`` raises (or on Ctrl-C); its name starts with
    a dot and ends in ``.tmp``, so that leftovers of a killed process are easy to clean."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        write(tmp)
        os.chmod(tmp, _MODE)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def save_figure(fig, path, **kwargs) -> Path:
    """``fig.savefig`` as a PNG, atomically."""
    return atomic_write(path, lambda tmp: fig.savefig(tmp, format="png", **kwargs))


# -- tables a spreadsheet opens -----------------------------------------------------------
#: a text cell starting with one of these is a formula to a spreadsheet (OWASP's list)
_FORMULA_STARTS = ("=", "+", "-", "@", "\t", "\r")


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def spreadsheet_text(value):
    """``value`` as a spreadsheet shows it as text: a text cell that starts with ``=``, ``+``,
    ``-``, ``@``, a tab or a carriage return gets a leading ``'`` (OWASP's rule for CSV
    injection); numbers, and text that reads as a number (``-1.5``), stay as they are."""
    if isinstance(value, str) and value.startswith(_FORMULA_STARTS) and not _is_number(value):
        return "'" + value
    return value


def plain_text(value):
    """The inverse of :func:`spreadsheet_text`, for floatover's own reading of its tables."""
    if isinstance(value, str) and value[:1] == "'" and value[1:].startswith(_FORMULA_STARTS):
        return value[1:]
    return value


def write_csv(path, frame, **to_csv) -> Path:
    """``frame.to_csv(path)`` atomically, its text cells written as text for spreadsheets
    (:func:`spreadsheet_text`); OutputError naming the file when it cannot be written (a
    full disk, a file size limit): the old file, if any, stays whole."""
    frame = frame.copy()
    for name in frame.columns:
        if _text(frame[name].dtype):
            frame[name] = frame[name].map(spreadsheet_text)
    if _text(frame.index.dtype):
        frame.index = frame.index.map(spreadsheet_text)
    try:
        return atomic_write(path, lambda tmp: frame.to_csv(tmp, **to_csv))
    except OSError as exc:
        raise OutputError(f"{path}: cannot be written ({exc.strerror or exc})") from None


def read_csv(path, **read_csv_kw):
    """A table written by :func:`write_csv`, its text cells as they were."""
    import pandas as pd

    frame = pd.read_csv(path, **read_csv_kw)
    for name in frame.columns:
        if _text(frame[name].dtype):
            frame[name] = frame[name].map(plain_text)
    return frame


def _text(dtype) -> bool:
    """Whether a column holds text: object (pandas 2) or the string dtype (pandas 3)."""
    import pandas as pd

    return pd.api.types.is_object_dtype(dtype) or pd.api.types.is_string_dtype(dtype)
