"""Scenes: a mechanism, its links, the effects, the integrator and the run, as ``ked run``
reads them from TOML. Every way of making or changing one goes through the runtime's own
parser and validation, so a scene accepted here is accepted by the CLI, and a bad one raises
:class:`ked.SceneError` with the CLI's message.
"""

from __future__ import annotations

import json
import os
from typing import Any, Dict, Mapping, Union

from . import _ked

__all__ = ["Scene"]


class Scene:
    """A validated scene. Make one with :meth:`load`, :meth:`from_dict` or :meth:`from_toml`;
    change it with :meth:`set`. It is plain data (its canonical TOML text, quantities in SI,
    and the name of its file), so it pickles to other processes and Dask workers.
    """

    __slots__ = ("_text", "_file")

    def __init__(self, text: str, file: str) -> None:
        # Internal: ``text`` is already canonical and valid (from the native module).
        self._text = text
        self._file = file

    @classmethod
    def load(cls, path: Union[str, "os.PathLike[str]"]) -> "Scene":
        """Reads and validates a scene file, as ``ked run PATH`` does."""
        return cls(_ked.scene_load(os.fspath(path)), os.fspath(path))

    @classmethod
    def from_toml(cls, text: str, file: str = "<text>") -> "Scene":
        """Parses and validates scene TOML text; ``file`` names it in errors."""
        return cls(_ked.scene_from_text(text, file), file)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], file: str = "<dict>") -> "Scene":
        """A scene from nested dicts with the keys and values of a scene file (quantities as
        numbers in SI or strings with units, ``"7 in"``; a None value is an absent field, as
        :meth:`to_dict` writes it), validated as a file is; ``file`` names it in errors."""
        if not isinstance(data, Mapping):
            raise TypeError(f"Scene.from_dict: expected a dict, got {type(data).__name__}")
        return cls(_ked.scene_from_dict(dict(data), file), file)

    @property
    def file(self) -> str:
        """The file the scene came from (or the label given to ``from_dict``/``from_toml``)."""
        return self._file

    @property
    def title(self) -> str:
        return self.to_dict().get("title", "")

    def set(self, path: str, value: Any) -> "Scene":
        """Sets the field at a dotted ``path`` (``"drive.speed"``, ``"effects.damping_ratio"``,
        ``"links.coupler.elements"``) to ``value``, a number (SI), a string with units
        (``"300 rpm"``), a bool, a list or a dict (None removes the field: its default), and
        validates the whole scene again. The
        scene changes only if it validates; otherwise :class:`ked.SceneError` names the field
        and the value. Returns the scene, so that calls chain."""
        if not isinstance(path, str):
            raise TypeError(f"Scene.set: the field path must be a string, got {path!r}")
        self._text = _ked.scene_set(self._text, self._file, path, value)
        return self

    def with_(self, path: str, value: Any) -> "Scene":
        """A copy with one field set (see :meth:`set`); this scene is unchanged."""
        return self.copy().set(path, value)

    def copy(self) -> "Scene":
        return Scene(self._text, self._file)

    def to_toml(self) -> str:
        """The scene as TOML (quantities in SI) that ``ked run`` reads back to the same scene."""
        return self._text

    def to_dict(self) -> Dict[str, Any]:
        """The scene as nested dicts, every quantity in SI."""
        return json.loads(_ked.scene_json(self._text, self._file))

    def save(self, path: Union[str, "os.PathLike[str]"]) -> None:
        """Writes :meth:`to_toml` to ``path`` (for ``ked run``)."""
        with open(path, "w", encoding="utf-8") as f:
            f.write(self._text)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Scene) and self._text == other._text

    def __hash__(self) -> int:
        return hash(self._text)

    def __repr__(self) -> str:
        title = self.title
        return f"<ked.Scene {self._file!r}{': ' + title if title else ''}>"

    def __getstate__(self):
        return (self._text, self._file)

    def __setstate__(self, state) -> None:
        self._text, self._file = state
