"""Errors for bad input: each names the file and, where it can, the line, row or key."""

from __future__ import annotations

from pathlib import Path


class InputError(ValueError):
    """Bad input from a user-supplied file or value.

    The message reads ``<source>[:<where>]: <what is wrong>`` so a user can go straight to the
    offending place; the CLI prints it as one line and exits with code 2.
    """

    def __init__(self, source: str | Path, message: str, where: str | int | None = None) -> None:
        self.source = str(source)
        self.where = where
        self.reason = message
        prefix = self.source if where is None else f"{self.source}:{where}"
        super().__init__(f"{prefix}: {message}")

    def __reduce__(self) -> tuple[type[InputError], tuple[str, str, str | int | None]]:
        """Pickle with the constructor's arguments (errors cross process pools in sweeps)."""
        return (type(self), (self.source, self.reason, self.where))


class HeatmapFormatError(InputError):
    """A raw log, Parquet heatmap or detections file does not follow its format."""


class LayoutFormatError(InputError):
    """An Objects.xml simulation config or a layout picture is malformed."""


class ConfigError(ValueError):
    """A configuration value has the wrong type or lies out of range (message names the key)."""
