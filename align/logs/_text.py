"""What the CSV and PSINS readers share: the file's lines, numeric rows, increasing time, the one error form.

Every refusal is a ``ValueError`` of one line, ``IMU log PATH: ...``, naming the line and field.
"""

from __future__ import annotations

import numpy as np


def fail(path, message: str):
    """Raise the reader's ``ValueError``: ``IMU log {path}: {message}``."""
    raise ValueError(f"IMU log {path}: {message}")


def read_lines(path) -> list[str]:
    """The text lines of the file (UTF-8, a byte-order mark dropped); a clear refusal of binary or unreadable files."""
    try:
        with open(path, encoding="utf-8-sig") as fh:
            return fh.read().splitlines()
    except UnicodeDecodeError as exc:
        fail(path, f"not a text file (byte {exc.start} is not UTF-8); expected a CSV or PSINS .imu text log")
    except OSError as exc:
        raise ValueError(f"cannot read IMU log {path}: {exc.strerror or exc}") from None


def numeric_rows(path, rows, names):
    """Float array (n, k) from [(lineno, [field, ...]), ...]; refuses bad counts, text, NaN, inf."""
    k = len(names)
    for lineno, fields in rows:
        if len(fields) != k:
            fail(path, f"line {lineno}: {len(fields)} fields, expected {k} ({', '.join(names)})")
        if "_" in "".join(fields):  # Python and numpy read 1_0 as 10: a typo, not a number of a log
            name, text = next((n, t) for n, t in zip(names, fields) if "_" in t)
            fail(path, f"line {lineno}: {name} {text!r} is not a number")
    try:
        data = np.array([f for _, f in rows], dtype=float).reshape(len(rows), k)
    except ValueError:
        data = None
    if data is None:
        for lineno, fields in rows:
            for name, text in zip(names, fields):
                try:
                    float(text)
                except ValueError:
                    fail(path, f"line {lineno}: {name} {text!r} is not a number")
        fail(path, "data rows are not numeric")  # pragma: no cover - float() and numpy agree
    bad = ~np.isfinite(data)
    if np.any(bad):
        i, j = np.argwhere(bad)[0]
        fail(
            path,
            f"line {rows[i][0]}: {names[j]} = {data[i, j]} is not finite (NaN and infinity are not allowed in a log)",
        )
    return data


def check_time(path, t, linenos):
    """Refuse a time column ``t`` (s, shape (n,)) that does not strictly increase, naming the line (``linenos[i]``)."""
    step = np.diff(t)
    bad = step <= 0
    if np.any(bad):
        i = int(np.argmax(bad)) + 1
        fail(
            path,
            f"line {linenos[i]}: t = {t[i]:.9g} s does not increase (previous row t = {t[i - 1]:.9g} s); "
            "t must be strictly increasing",
        )
