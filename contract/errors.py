"""The error every stage raises for bad input: one line naming the file, the key and the problem."""

from __future__ import annotations

__all__ = ["ScenarioError"]


class ScenarioError(ValueError):
    """Bad scenario input. ``str(err)`` is one line: ``FILE: KEY: problem``."""

    def __init__(self, message: str, *, file: str | None = None, key: str | None = None):
        self.file = file
        self.key = key
        self.problem = message
        parts = [p for p in (file, key) if p]
        super().__init__(": ".join([*parts, message]))

    def with_file(self, file: str) -> ScenarioError:
        return ScenarioError(self.problem, file=file, key=self.key)
