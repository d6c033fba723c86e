"""Output folders of the command line, made and checked before any work starts.

A folder that cannot be written (``/proc/x``, a read-only mount, a file in the way) is one line
and exit status 2 at the start, not a traceback after the work: ``playground run`` used to play
the scenario and report it crashed, ``optimise`` and ``figures`` ended in a traceback, and
``optimise`` wrote its ``--preset-dir`` only after the whole search. A refused call leaves no
folder behind.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from app.errors import InvalidArgument


def make_dir(path: Path | str, flag: str, *, keep: bool = True) -> Path:
    """Create the folder ``path`` (and its parents) and check that a file can be written in it
    (a temporary one, removed again); ``InvalidArgument`` naming ``flag`` if not, with the
    folders this call created removed again. ``keep=False`` only probes: those folders are
    removed in any case (a command that writes nothing before its end, or whose later checks
    may still refuse it)."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise InvalidArgument(f"{flag} {p} is not a folder")
    missing = [q for q in (p, *p.parents) if not q.exists()]  # deepest first
    try:
        p.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=p):
            pass
    except OSError as e:
        _remove(missing)
        raise InvalidArgument(f"{flag} {p}: cannot write there ({e.strerror or e})") from None
    if not keep:
        _remove(missing)
    return p


def nonempty_arg(what: str):  # noqa: ANN201 - an argparse type
    """An argparse type refusing an empty or blank value, which would silently mean something
    else: ``Path("")`` is the current folder (``--out ""`` wrote the outputs where the command
    ran), and ``serve --scenario ""`` served the default scenario."""

    def check(text: str) -> str:
        if not text.strip():
            raise argparse.ArgumentTypeError(f"expected {what}, got an empty value")
        return text

    return check


#: The argparse type of a folder flag (``--out``, ``--preset-dir``).
folder_arg = nonempty_arg("a folder")


def _remove(folders: list[Path]) -> None:
    """Remove the (empty) folders, deepest first; one that is not there or not empty stays."""
    for q in folders:
        try:
            q.rmdir()
        except OSError:
            pass


#: The files ``playground run`` writes into a scenario's folder (a match writes all but
#: com_zmp.png); ``metrics.json``, with the verdict, is written last.
RUN_FILES = ("metrics.json", "trajectory.csv", "events.log", "field.png", "com_zmp.png")


def clear_run_files(folder: Path) -> None:
    """Remove an earlier run's :data:`RUN_FILES` from ``folder`` before a run writes its own:
    a run interrupted while writing (its workers are killed) then leaves no ``metrics.json``
    beside the files it did write, and none of an older run's files is left looking like
    this run's (a match beside a one-robot run's com_zmp.png)."""
    for name in RUN_FILES:
        (folder / name).unlink(missing_ok=True)
