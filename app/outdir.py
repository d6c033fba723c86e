"""Output folders of the command line, made and checked before any work starts.

A folder that cannot be written (``/proc/x``, a read-only mount, a file in the way) is one line
and exit status 2 at the start, not a traceback after the work: ``playground run`` used to play
the scenario and report it crashed, ``optimise`` and ``figures`` ended in a traceback, and
``optimise`` wrote its ``--preset-dir`` only after the whole search. A refused call leaves no
folder behind.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

from app.errors import InvalidArgument


def make_dirs(*folders: tuple[Path | str, str], keep: bool = True) -> list[Path]:
    """Create each ``(path, flag)`` folder (and its parents) and check that a file can be
    written in it (a temporary one, removed again). If one cannot be, the folders this call
    created are removed again and ``InvalidArgument`` names its ``flag``. ``keep=False`` only
    probes: the folders this call created are removed again in any case (a command that writes
    nothing before its end, or whose later checks may still refuse it)."""
    made: list[Path] = []
    out: list[Path] = []
    try:
        for path, flag in folders:
            p = Path(path)
            if p.exists() and not p.is_dir():
                raise InvalidArgument(f"{flag} {p} is not a folder")
            missing = [q for q in (p, *p.parents) if not q.exists()]
            try:
                p.mkdir(parents=True, exist_ok=True)
                made += reversed(missing)
                with tempfile.TemporaryFile(dir=p):
                    pass
            except OSError as e:
                msg = f"{flag} {p}: cannot write there ({e.strerror or e})"
                raise InvalidArgument(msg) from None
            out.append(p)
    except InvalidArgument:
        _remove(made)
        raise
    if not keep:
        _remove(made)
    return out


def _remove(made: list[Path]) -> None:
    for q in reversed(made):
        try:
            q.rmdir()
        except OSError:
            pass


def make_dir(path: Path | str, flag: str, *, keep: bool = True) -> Path:
    """:func:`make_dirs` of one folder."""
    return make_dirs((path, flag), keep=keep)[0]
