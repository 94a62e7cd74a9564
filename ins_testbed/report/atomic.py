"""Files written whole or not at all: a temporary file beside the target, renamed onto it once it is whole.

:func:`atomic_output` opens one, :func:`write_text_atomic` writes a text through it; every table, summary and
figure the testbed writes goes through them, so that a reader, an interruption or a second process writing
the same file never sees half of it (the last writer wins whole).  Standard library only.
"""

from __future__ import annotations

import contextlib
import os
import secrets
from pathlib import Path


@contextlib.contextmanager
def atomic_output(path, newline: str | None = None, binary: bool = False):
    """Open a file to write ``path`` whole or not at all: text (UTF-8), or bytes with ``binary``.

    Yields a file handle on a temporary file beside ``path`` (``.NAME.PID.RANDOM.tmp``: a name of its own for
    every writer, so two processes never share one); when the block ends without an error the file is
    flushed to disk and renamed onto ``path`` (``os.replace``: atomic on one file system), otherwise removed
    and ``path`` left as it was.  ``newline``: as for :func:`open` (``""`` for the :mod:`csv` module).
    """
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp")
    how = {"mode": "xb"} if binary else {"mode": "x", "newline": newline, "encoding": "utf-8"}
    try:
        fh = open(tmp, **how)  # "x": a new file, with the umask's permissions as open gives
    except OSError as exc:  # named by the file asked for, not the temporary one
        raise OSError(exc.errno, exc.strerror, str(path)) from None
    try:
        with fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def write_text_atomic(path: Path, text: str) -> None:
    """``text`` to ``path`` (UTF-8) through :func:`atomic_output`: the old file or the new one, never half."""
    with atomic_output(path) as fh:
        fh.write(text)
