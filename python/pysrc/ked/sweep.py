"""``ked.sweep``: many scenes (or one scene over a grid of field values), each run as an
independent task, on a Dask distributed client or on local processes, gathered into one table.
A point that fails is a row with its error message, not a failed sweep. ``ked study`` stays the
single-machine (rayon) path for the accuracy-versus-cost study.
"""

from __future__ import annotations

import itertools
import os
import time
from typing import Any, Dict, Iterable, List, Mapping, Optional, Sequence, Tuple, Union

from .errors import KedError
from .scene import Scene

__all__ = ["grid", "sweep"]

# One point: its parameters (shown as the row's first columns) and its scene, or the error
# that made it (a grid value that does not validate).
Point = Tuple[Dict[str, Any], Optional[Scene], Optional[str]]


def grid(scene: Scene, axes: Mapping[str, Sequence[Any]]) -> List[Point]:
    """The points of a full grid: every combination of the values of ``axes`` (dotted field
    paths to lists of values, as :meth:`ked.Scene.set` takes them) applied to copies of
    ``scene``, the last axis varying fastest. A combination that does not validate is kept
    as a point with its error (it becomes a failed row of the sweep)."""
    if not isinstance(scene, Scene):
        raise TypeError(f"grid: expected a ked.Scene, got {type(scene).__name__}")
    names = list(axes)
    for name in names:
        if isinstance(axes[name], (str, bytes)) or not isinstance(axes[name], Iterable):
            raise TypeError(f"grid: {name}: expected a list of values, got {axes[name]!r}")
    points: List[Point] = []
    for values in itertools.product(*(list(axes[n]) for n in names)):
        params = dict(zip(names, values))
        s = scene.copy()
        try:
            for name, value in params.items():
                s.set(name, value)
        except KedError as e:
            points.append((params, None, f"{type(e).__name__}: {e}"))
        else:
            points.append((params, s, None))
    return points


def _points(scenes_or_grid: Any, scene: Optional[Scene]) -> List[Point]:
    if isinstance(scenes_or_grid, Mapping):
        if scene is None:
            raise TypeError("sweep: a grid (a dict of field paths to values) needs the scene it varies: sweep(grid, scene=...)")
        return grid(scene, scenes_or_grid)
    points: List[Point] = []
    for item in scenes_or_grid:
        if isinstance(item, Scene):
            points.append(({"scene": item.file}, item, None))
        elif isinstance(item, (str, os.PathLike)):
            try:
                points.append(({"scene": os.fspath(item)}, Scene.load(item), None))
            except KedError as e:
                points.append(({"scene": os.fspath(item)}, None, f"{type(e).__name__}: {e}"))
        elif isinstance(item, tuple) and len(item) == 3:
            points.append(item)  # a point of ked.grid
        else:
            raise TypeError(f"sweep: expected ked.Scene objects, scene paths or ked.grid points, got {item!r}")
    return points


def _row(params: Dict[str, Any], result: Any = None, error: Optional[str] = None, wall: float = float("nan")) -> Dict[str, Any]:
    row: Dict[str, Any] = dict(params)
    row["ok"] = error is None
    row["error"] = error
    if result is not None:
        s = result.summary
        row["steady_after"] = s["revolutions_to_steady_state"]
        row["steps"] = s["steps"]
        for link, p in s["peak_strains"].items():
            row[f"{link}_bending_ustrain_max"] = p["bending_ustrain_max"]
            row[f"{link}_bending_ustrain_min"] = p["bending_ustrain_min"]
            row[f"{link}_axial_ustrain_max"] = p["axial_ustrain_max"]
            row[f"{link}_axial_ustrain_min"] = p["axial_ustrain_min"]
        row["max_deflection_over_length"] = s["max_deflection_over_length"]
        row["warnings"] = len(s["warnings"])
    row["wall_time_s"] = wall
    return row


def _run_point(point: Point) -> Dict[str, Any]:
    """One task: runs a point and returns its row (a failure is a row with its message)."""
    from .analyses import run

    params, scene, error = point
    if scene is None:
        return _row(params, error=error)
    started = time.perf_counter()
    try:
        result = run(scene)
    except Exception as e:  # noqa: BLE001 - every failure is kept as the point's row
        return _row(params, error=f"{type(e).__name__}: {e}", wall=time.perf_counter() - started)
    return _row(params, result, wall=time.perf_counter() - started)


def _table(rows: List[Dict[str, Any]]):
    try:
        import pandas
    except ImportError:
        return rows
    return pandas.DataFrame(rows)


def sweep(scenes_or_grid: Union[Mapping[str, Sequence[Any]], Iterable[Any]], client: Any = None, *,
          scene: Optional[Scene] = None, max_workers: Optional[int] = None):
    """Runs every point of a sweep (``ked.run``) as an independent task and gathers one table.

    ``scenes_or_grid`` is a list of :class:`ked.Scene` objects or scene paths, a list of
    :func:`ked.grid` points, or a grid: a dict of dotted field paths to lists of values
    (``{"drive.speed": ["200 rpm", "373 rpm"], "effects.damping_ratio": [0.01, 0.02]}``),
    applied to ``scene``.

    ``client``: a ``dask.distributed.Client`` (a ``LocalCluster``'s, or one connected to a
    scheduler by address, ``Client("tcp://host:8786")``): each point is one task
    (``client.submit``), run on its workers, which need ``ked`` installed. Without a client,
    the points run on local processes (``concurrent.futures.ProcessPoolExecutor`` with
    ``max_workers``, default the machine's cores).

    Returns a pandas DataFrame when pandas is installed, else a list of dicts: one row per
    point in the order given, with its parameters, ``ok``, ``error`` (the message of a failed
    point: a value that does not validate, a run with no steady state, a lost worker),
    ``steady_after``, ``steps``, each link's peak strains (``<link>_bending_ustrain_max`` ...,
    microstrain), ``max_deflection_over_length``, ``warnings`` (their count) and
    ``wall_time_s``.
    """
    points = _points(scenes_or_grid, scene)
    rows: List[Dict[str, Any]] = []
    if client is not None:
        futures = [client.submit(_run_point, p, pure=False) for p in points]
        for p, f in zip(points, futures):
            try:
                rows.append(f.result())
            except Exception as e:  # noqa: BLE001 - a lost worker or task is the point's row
                rows.append(_row(p[0], error=f"{type(e).__name__}: {e}"))
        return _table(rows)
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(max_workers=max_workers) as pool:
        futures = [pool.submit(_run_point, p) for p in points]
        for p, f in zip(points, futures):
            try:
                rows.append(f.result())
            except Exception as e:  # noqa: BLE001 - a crashed process is the point's row
                rows.append(_row(p[0], error=f"{type(e).__name__}: {e}"))
    return _table(rows)
