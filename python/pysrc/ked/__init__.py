"""ked: kineto-elastodynamics of planar mechanisms with flexible links, from Python.

The element kernels of the Rust crate ``ked-kernels`` (straight-line code generated from the
exact derivation) and the exact derivation itself:

>>> import ked
>>> M = ked.kernel("quintic", "mass", "global", L=0.3, m=0.22, theta=0.5)
>>> M.shape
(8, 8)

Scenes, validated as ``ked run`` validates them, runs, modes, effects and sweeps:

>>> scene = ked.Scene.load("runtime/scenes/hossne-fourbar.toml").set("drive.speed", "300 rpm")
>>> result = ked.run(scene)          # ked.RunResult: NumPy arrays, result.to_pandas()
>>> table = ked.sweep({"drive.speed": ["200 rpm", "373 rpm"]}, scene=scene)

Bad input raises :class:`ked.SceneError` (file, line, field, value), a failed run
:class:`ked.RunError`.
"""

from __future__ import annotations

import json
import math
from typing import Any, Dict, Union

import numpy as np

from . import _ked
from .analyses import EffectsResult, ModesResult, RunResult, effects, modes, run
from .errors import KedError, RunError, SceneError
from .scene import Scene
from .sweep import grid, sweep

__all__ = [
    "kernel", "derive", "INPUTS", "ELEMENTS",
    "Scene", "run", "modes", "effects", "sweep", "grid",
    "RunResult", "ModesResult", "EffectsResult",
    "KedError", "SceneError", "RunError",
]

#: The input names ``ked.kernel`` accepts (those of ``ked kernel --set``).
INPUTS = tuple(_ked.INPUTS)

#: The checked-in elements and their transverse continuity.
ELEMENTS = {"cubic": 1, "quintic": 2, "septic": 3}


def kernel(element: str, block: str, frame: str = "local", **values: float) -> np.ndarray:
    """One block of a checked-in element, evaluated by the generated kernel.

    ``element`` is ``"cubic"``, ``"quintic"`` (the thesis element) or ``"septic"``;
    ``block`` one of ``mass``, ``gyroscopic``, ``stiffness``, ``centrifugal``,
    ``tangential``, ``geometric_stiffness``, ``dynamic_stiffness``, ``load``,
    ``load_accel``, ``gravity_load``, ``shape_u``, ``shape_u_x``, ``shape_w``,
    ``shape_w_x``, ``shape_w_xx`` (element frame or global axes), ``frame_damping`` or
    ``frame_stiffness`` (global axes only); ``frame`` is ``"local"`` or ``"global"``.
    ``values`` are the inputs by the symbol names of ``ked kernel --set`` (``L``, ``m``,
    ``EA``, ``EI``, ``thetadot``, ``thetaddot``, ``theta``, ``x1dot``, ``y1dot``,
    ``x1ddot``, ``y1ddot``, ``gX``, ``gY``, ``P0``, ``P1``, ``P2``, ``x``); missing ones are
    0, ``theta`` gives c = cos(theta), s = sin(theta).

    Returns a 2-D array for a matrix, a 1-D array for a vector. Raises ``KeyError`` for an
    unknown input name, ``TypeError`` for a value that is not a number, ``ValueError`` for an
    unknown element, block or frame, a value that is not finite, or a result that is not
    finite (L = 0).
    """
    numbers: Dict[str, float] = {}
    for name, value in values.items():
        try:
            numbers[name] = float(value)
        except (TypeError, ValueError):
            raise TypeError(f"{name}: {value!r} is not a number") from None
        if not math.isfinite(numbers[name]):
            raise ValueError(f"{name}: {value!r} is not finite")
    flat, rows, cols = _ked.kernel(element, block, frame, numbers)
    array = np.asarray(flat, dtype=np.float64)
    return array if cols == 1 else array.reshape(rows, cols)


def derive(element_or_continuity: Union[str, int], axial_continuity: int = 0) -> Dict[str, Any]:
    """The exact derivation of an element, as ``ked derive --format json`` prints it.

    ``element_or_continuity`` is a checked-in name (``"cubic"``, ``"quintic"``,
    ``"septic"``) or a transverse Hermite continuity k from 1 to 8. Returns a dict with
    ``element``, ``dofs``, ``dof_order``, ``equation`` and ``objects``: every derived object
    (``M_D``, ``K``, ``K_D``, ``Q``, ``M_T``, ...) as a list of rows of strings (a list of
    strings for a vector), each an exact polynomial that ``sympy.sympify`` parses
    (``^`` is a power, ``/`` an exact rational).
    """
    if isinstance(element_or_continuity, str):
        if element_or_continuity not in ELEMENTS:
            raise ValueError(f"element: unknown element {element_or_continuity!r} (known: {', '.join(ELEMENTS)}; or pass a continuity k)")
        if axial_continuity != 0:
            raise ValueError("axial_continuity: the named elements are axial-linear; pass a continuity k for another axial order")
        k = ELEMENTS[element_or_continuity]
    elif isinstance(element_or_continuity, int) and not isinstance(element_or_continuity, bool):
        k = element_or_continuity
    else:
        raise TypeError(f"element_or_continuity: {element_or_continuity!r} is neither an element name nor an integer")
    if k < 1 or axial_continuity < 0:
        raise ValueError(f"continuity: k = {k}, axial continuity = {axial_continuity} (k must be 1..=8, the axial one 0..=8)")
    return json.loads(_ked.derive_json(k, axial_continuity))
