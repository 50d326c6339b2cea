"""The errors of blade-sim: ``InputError`` for bad input in files, command lines and FMU parameters (one line naming
the source, the field and the rule), ``NumericalError`` for numerical conditions of a computation (a Floquet
multiplier too close to 1, a divergence). Misuse of the Python API raises ``ValueError`` or ``TypeError``."""

from __future__ import annotations

import tomllib
from pathlib import Path

__all__ = ["InputError", "NumericalError", "read_toml"]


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


def read_toml(path: str | Path) -> tuple[dict, str]:
    """Parse a TOML file (data only, nothing executed); returns (data, text). Errors name the file."""
    src = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(src, "file", "no such file") from None
    except OSError as e:
        raise InputError(src, "file", f"cannot be read ({e.strerror})") from None
    try:
        return tomllib.loads(text), text
    except tomllib.TOMLDecodeError as e:
        raise InputError(src, "toml", f"not valid TOML ({e})") from None
