"""User-facing errors: the CLI prints them as one line and exits non-zero, never with a traceback."""

from __future__ import annotations

import difflib
from collections.abc import Iterable


class CosimError(Exception):
    """An error caused by the user's input or an FMU, reported without a traceback."""


class ScenarioError(CosimError):
    """A connection file is malformed: the message names the file, the key and the problem."""

    def __init__(self, path: object, key: str, problem: str):
        self.path, self.key, self.problem = path, key, problem
        super().__init__(f"{path}: {key}: {problem}" if key else f"{path}: {problem}")


class ExportError(CosimError):
    """A Modelica model cannot be exported as an FMU."""


class SimulationError(CosimError):
    """A slave failed during a run (an FMU returned an error, an output became NaN, ...)."""


def did_you_mean(name: str, candidates: Iterable[str]) -> str:
    """A ' (did you mean ...?)' suffix naming the closest candidate, or '' when none is close.

    Swapped letters (stpe for step) are the commonest typo, so a candidate with the same letters wins."""
    candidates = list(candidates)
    close = [c for c in candidates if sorted(c) == sorted(name)] or \
        difflib.get_close_matches(name, candidates, n=1, cutoff=0.5)
    return f" (did you mean '{close[0]}'?)" if close else ""
