"""Typed reading of the project's TOML files (scenarios, campaigns), with errors that name the file, the key
and the problem, and suggest the nearest valid name."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

from cosim.errors import CosimError, ScenarioError, did_you_mean


class TomlReader:
    """Typed access to the parsed TOML with errors that name the file and the key."""

    def __init__(self, path: Path):
        self.path = path
        self.swapped: set[str] = set()  # slaves whose FMU was given with --fmu

    @classmethod
    def read(cls, path: Path, kind: str, top_keys: tuple[str, ...]) -> tuple[TomlReader, str, dict]:
        """Read a `kind` file (scenario, campaign): the reader, the text and the parsed top-level table."""
        reader = cls(path)
        try:
            text = path.read_text()
        except OSError as error:
            raise CosimError(f"cannot read {kind} {path}: {error.strerror}") from None
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as error:
            raise reader.error("", f"not valid TOML: {error}") from None
        reader.table("", top_keys, data)
        return reader, text, data

    def error(self, key: str, problem: str) -> ScenarioError:
        return ScenarioError(self.path, key, problem)

    def table(self, key: str, allowed: tuple[str, ...], value) -> dict:
        if not isinstance(value, dict):
            raise self.error(key, f"must be a table, not {type(value).__name__}")
        for name in value:
            if name not in allowed:
                raise self.error(f"{key}.{name}" if key else name,
                                 f"unknown key{did_you_mean(name, allowed)}; valid keys: {', '.join(allowed)}")
        return value

    def number(self, table: dict, key: str, name: str, default=None, integer: bool = False):
        value = table.get(name, default)
        if value is None:
            raise self.error(f"{key}.{name}", "is required")
        if isinstance(value, bool) or not isinstance(value, (int, float)) or (integer and not isinstance(value, int)) \
                or not math.isfinite(value):
            raise self.error(f"{key}.{name}", f"must be {'an integer' if integer else 'a finite number'}, "
                                              f"not {value!r}")
        return value

    def string(self, table: dict, key: str, name: str, default=None, choices: tuple[str, ...] = ()):
        value = table.get(name, default)
        if value is None:
            raise self.error(f"{key}.{name}", "is required")
        if not isinstance(value, str):
            raise self.error(f"{key}.{name}", f"must be a string, not {value!r}")
        if choices and value not in choices:
            raise self.error(f"{key}.{name}", f"'{value}' is not one of {', '.join(choices)}"
                                              f"{did_you_mean(value, choices)}")
        return value
