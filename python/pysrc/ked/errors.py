"""The exceptions of ``ked``: every one a :class:`KedError`.

A :class:`SceneError` is what the CLI reports as bad input (exit code 2): its message is the
CLI's, and its attributes say where (``file``, ``line``, ``column``) and what (``field``,
``value``, ``problem``). A :class:`RunError` is a scene that validates but cannot be run to a
result (no steady state, divergence, a singular model): ``kind`` is ``"not_steady"``,
``"diverged"``, ``"model"``, ``"scene"`` or ``"argument"``.
"""

from __future__ import annotations

from typing import Optional

__all__ = ["KedError", "SceneError", "RunError"]


class KedError(Exception):
    """Base class of every error ``ked`` raises for bad input or a failed computation."""


class SceneError(KedError, ValueError):
    """A scene that does not read or does not validate, as ``ked run`` reports it.

    Attributes: ``file`` (the path, or the label given to ``Scene.from_dict``), ``line`` and
    ``column`` (for errors in the TOML text; None otherwise), ``field`` (the dotted field,
    e.g. ``"drive.speed"``, where known), ``value`` (the value as written) and ``problem``.
    """

    def __init__(self, message: str, *, file: str = "", line: Optional[int] = None, column: Optional[int] = None,
                 field: Optional[str] = None, value: Optional[str] = None, problem: str = "") -> None:
        super().__init__(message)
        self.file = file
        self.line = line
        self.column = column
        self.field = field
        self.value = value
        self.problem = problem

    def __reduce__(self):  # picklable with its attributes (a Dask worker sends it back)
        return (_rebuild_scene_error, (str(self), self.file, self.line, self.column, self.field, self.value, self.problem))


class RunError(KedError, RuntimeError):
    """A valid scene whose computation failed; ``kind`` classifies it (see the module doc)."""

    def __init__(self, message: str, *, file: str = "", kind: str = "model", problem: str = "") -> None:
        super().__init__(message)
        self.file = file
        self.kind = kind
        self.problem = problem

    def __reduce__(self):
        return (_rebuild_run_error, (str(self), self.file, self.kind, self.problem))


def _rebuild_scene_error(message, file, line, column, field, value, problem):
    return SceneError(message, file=file, line=line, column=column, field=field, value=value, problem=problem)


def _rebuild_run_error(message, file, kind, problem):
    return RunError(message, file=file, kind=kind, problem=problem)
