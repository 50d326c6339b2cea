"""The errors of blade-sim: ``InputError`` for bad input in files, command lines and FMU parameters (one line naming
the source, the field and the rule), ``NumericalError`` for numerical conditions of a computation (a Floquet
multiplier too close to 1, a divergence). Misuse of the Python API raises ``ValueError`` or ``TypeError``."""

from __future__ import annotations

import tomllib
from pathlib import Path

__all__ = ["InputError", "NumericalError", "read_toml", "read_text", "MAX_INPUT_BYTES", "MAX_NESTING"]


class InputError(ValueError):
    """Bad input in a file or an argument.

    The message is one line, ``"<source>: <field>: <rule>"``, so that the CLI can print it as it is and exit 2.
    """

    def __init__(self, source: str, field: str, rule: str):
        self.source = str(source)
        self.field = field
        self.rule = rule
        super().__init__(f"{self.source}: {field}: {rule}")

    def __reduce__(self):  # picklable across process pools
        return (InputError, (self.source, self.field, self.rule))


class NumericalError(RuntimeError):
    """A numerical condition of a computation, not of its input (a per-rev crossing, a divergence); one line."""


MAX_INPUT_BYTES = 4 * 1024 * 1024  # a scenario or blade file: far above any real one (a 1000-station blade: 100 kB)
MAX_NESTING = 16  # tables and arrays within each other (the deepest real key: cosimulation.fmus.<name>.parameters)


def read_text(path: str | Path, what: str = "file", limit: int = MAX_INPUT_BYTES) -> str:
    """The UTF-8 text of a regular file of at most ``limit`` bytes; anything else (no file, a directory, a FIFO
    or device, too large, not UTF-8, unreadable) is an InputError naming the file. Never blocks on a FIFO."""
    import os
    import stat

    src = str(path)
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise InputError(src, what, "no such file") from None
    except OSError as e:
        raise InputError(src, what, f"cannot be read ({e.strerror})") from None
    if not stat.S_ISREG(st.st_mode):
        kind = "a directory" if stat.S_ISDIR(st.st_mode) else "a FIFO" if stat.S_ISFIFO(st.st_mode) else \
            "a device or special file"
        raise InputError(src, what, f"is {kind}, not a regular file")
    if st.st_size > limit:
        raise InputError(src, what, f"is {st.st_size} bytes, more than the {limit} allowed")
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))  # a file swapped for a FIFO: no hang
        with os.fdopen(fd, "rb") as f:
            data = f.read(limit + 1)
    except OSError as e:
        raise InputError(src, what, f"cannot be read ({e.strerror})") from None
    if len(data) > limit:
        raise InputError(src, what, f"is more than the {limit} bytes allowed")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise InputError(src, what, f"is not UTF-8 text (byte {e.start})") from None


def read_toml(path: str | Path) -> tuple[dict, str]:
    """Parse a TOML file (data only, nothing executed): (data, text). Bounded: a regular UTF-8 file of at most
    MAX_INPUT_BYTES, at most MAX_NESTING levels of tables and arrays, no dates or times (no key takes one). Errors
    are one line naming the file."""
    src = str(path)
    text = read_text(path)
    # a bound before the parser recurses (brackets in strings only overestimate it), walked only where there are
    # enough brackets to nest too deep
    depth = max_depth = 0
    deep_enough = text.count("[") + text.count("{") > 2 * MAX_NESTING
    for ch in text if deep_enough else "":
        if ch in "[{":
            depth += 1
            max_depth = max(max_depth, depth)
        elif ch in "]}":
            depth -= 1
    if max_depth > 2 * MAX_NESTING:
        raise InputError(src, "toml", f"nests arrays or tables {max_depth} deep, more than {MAX_NESTING} allowed")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise InputError(src, "toml", f"not valid TOML ({e})") from None
    except RecursionError:
        raise InputError(src, "toml", f"nests arrays or tables deeper than the {MAX_NESTING} allowed") from None
    _check_values(src, data, "", 0)
    return data, text


def _check_values(src: str, v, key: str, depth: int) -> None:
    import datetime

    if depth > MAX_NESTING:
        raise InputError(src, key or "toml", f"nests arrays or tables deeper than the {MAX_NESTING} allowed")
    if isinstance(v, dict):
        for k, x in v.items():
            _check_values(src, x, f"{key}.{k}" if key else k, depth + 1)
    elif isinstance(v, list):
        for i, x in enumerate(v):
            _check_values(src, x, f"{key}[{i}]", depth + 1)
    elif isinstance(v, (datetime.date, datetime.time)):
        raise InputError(src, key, f"is a TOML date or time ({v.isoformat()}); no key takes one")
