"""``ked.run``, ``ked.modes`` and ``ked.effects``: the computations of ``ked run``, ``ked
modes`` and ``ked effects`` on a :class:`ked.Scene`, returned as objects holding NumPy arrays
instead of written as files. Each has ``to_pandas()`` (pandas is optional: it is imported only
there).
"""

from __future__ import annotations

import json
from typing import Any, Dict, List, Optional, Tuple

import numpy as np

from . import _ked
from .scene import Scene

__all__ = ["RunResult", "ModesResult", "EffectsResult", "run", "modes", "effects"]


def _pandas():
    try:
        import pandas
    except ImportError:
        raise ImportError("to_pandas() needs pandas: pip install pandas") from None
    return pandas


def _scene(scene: Any) -> Scene:
    if isinstance(scene, Scene):
        return scene
    raise TypeError(f"expected a ked.Scene (ked.Scene.load(path)), got {type(scene).__name__}")


class RunResult:
    """The periodic steady state of a scene: every step of the steady revolution, in
    ascending crank angle (the rows of ``strains.csv``).

    Attributes:
        scene: the :class:`ked.Scene` that was run.
        links: the moving links' names (``input``, ``coupler``, ``output``).
        joints: the moving joints' names.
        dof_labels: the names of the global DOFs (the columns of ``dofs``).
        crank_deg: (n,) crank angle within the revolution, degrees.
        time: (n,) time, s.
        bending_ustrain, axial_ustrain: (n, links) midspan strains, microstrain.
        dofs: (n, dofs) every global DOF (m, rad, 1/m).
        joint_rigid, joint_displacement: (n, joints, 2) rigid position and elastic
            displacement of each moving joint in global axes, m.
        deflection_ratio: (n,) largest |w| / link length at each step.
        summary: what ``summary.json`` holds (peaks, steps, steady state, Floquet report).
        warnings: the warnings ``ked run`` prints.
    """

    def __init__(self, scene: Scene, raw: Dict[str, Any]) -> None:
        self.scene = scene
        self.links: Tuple[str, ...] = tuple(raw["links"])
        self.joints: Tuple[str, ...] = tuple(raw["joints"])
        self.dof_labels: Tuple[str, ...] = tuple(raw["dof_labels"])
        self.crank_deg = np.asarray(raw["crank_deg"], dtype=np.float64)
        self.time = np.asarray(raw["time"], dtype=np.float64)
        n = len(self.crank_deg)
        strains = np.asarray(raw["strains"], dtype=np.float64).reshape(n, len(self.links), 2)
        self.bending_ustrain = strains[:, :, 0].copy()
        self.axial_ustrain = strains[:, :, 1].copy()
        self.dofs = np.asarray(raw["dofs"], dtype=np.float64).reshape(n, len(self.dof_labels))
        joints = np.asarray(raw["joint_positions"], dtype=np.float64).reshape(n, len(self.joints), 2, 2)
        self.joint_rigid = joints[:, :, 0, :].copy()
        self.joint_displacement = joints[:, :, 1, :].copy()
        self.deflection_ratio = np.asarray(raw["deflection_ratio"], dtype=np.float64)
        self.summary: Dict[str, Any] = json.loads(raw["summary"])
        self.warnings: List[str] = list(raw["warnings"])

    @property
    def peak_strains(self) -> Dict[str, Dict[str, float]]:
        """Per link: ``bending_ustrain_max``/``_min``, ``axial_ustrain_max``/``_min``."""
        return self.summary["peak_strains"]

    def to_pandas(self):
        """``strains.csv`` as a DataFrame: one row per step and link, columns ``crank_deg``,
        ``link``, ``bending_ustrain``, ``axial_ustrain``."""
        pd = _pandas()
        k = len(self.links)
        return pd.DataFrame({
            "crank_deg": np.repeat(self.crank_deg, k),
            "link": np.tile(np.array(self.links, dtype=object), len(self.crank_deg)),
            "bending_ustrain": self.bending_ustrain.reshape(-1),
            "axial_ustrain": self.axial_ustrain.reshape(-1),
        })

    def __repr__(self) -> str:
        return f"<ked.RunResult {self.scene.file!r}: {len(self.crank_deg)} steps, links {', '.join(self.links)}>"


class ModesResult:
    """The natural frequencies along a revolution, as ``ked modes`` computes them, for both
    stiffness variants: ``"elastic"`` (speed-independent) and ``"dynamic"`` (the symmetric
    part of the whole stiffness at the scene's speed).

    Attributes:
        crank_deg: (angles,) the crank angles analysed, degrees.
        frequencies_hz: {variant: (angles, count)} ascending, Hz (negative: divergent).
        link_energy: {variant: (angles, count, links)} each mode's kinetic-energy share per link.
        shapes: {variant: (angles, count, dofs)} the M-orthonormal mode shapes.
        links, dof_labels, link_rigid, link_pinned_hz (each link's lone pinned–pinned
        frequency), reduced_dofs.
    """

    VARIANTS = ("elastic", "dynamic")

    def __init__(self, scene: Scene, raw: Dict[str, Any]) -> None:
        self.scene = scene
        self.links: Tuple[str, ...] = tuple(raw["links"])
        self.dof_labels: Tuple[str, ...] = tuple(raw["dof_labels"])
        self.link_rigid: Tuple[bool, ...] = tuple(raw["link_rigid"])
        self.link_pinned_hz = np.asarray(raw["link_pinned_hz"], dtype=np.float64)
        self.reduced_dofs: int = raw["reduced_dofs"]
        variant = raw["variant"]
        angles = np.asarray(raw["crank_deg"], dtype=np.float64)
        self.crank_deg = angles[[i for i, v in enumerate(variant) if v == "elastic"]]
        self.frequencies_hz: Dict[str, np.ndarray] = {}
        self.link_energy: Dict[str, np.ndarray] = {}
        self.shapes: Dict[str, np.ndarray] = {}
        for name in self.VARIANTS:
            rows = [i for i, v in enumerate(variant) if v == name]
            self.frequencies_hz[name] = np.asarray([raw["frequencies_hz"][i] for i in rows], dtype=np.float64)
            self.link_energy[name] = np.asarray([raw["link_energy"][i] for i in rows], dtype=np.float64)
            self.shapes[name] = np.asarray([raw["shapes"][i] for i in rows], dtype=np.float64)

    def to_pandas(self):
        """``modes.csv`` as a DataFrame: one row per crank angle, variant and mode, columns
        ``crank_deg``, ``variant``, ``mode`` (1-based), ``frequency_hz``, ``dominant_link``
        and ``ke_share_<link>``."""
        pd = _pandas()
        rows = []
        for name in self.VARIANTS:
            for a, deg in enumerate(self.crank_deg):
                for j, f in enumerate(self.frequencies_hz[name][a]):
                    shares = self.link_energy[name][a, j]
                    row = {"crank_deg": deg, "variant": name, "mode": j + 1, "frequency_hz": f,
                           "dominant_link": self.links[int(np.argmax(shares))]}
                    row.update({f"ke_share_{l}": s for l, s in zip(self.links, shares)})
                    rows.append(row)
        return pd.DataFrame(rows)

    def __repr__(self) -> str:
        return f"<ked.ModesResult {self.scene.file!r}: {len(self.crank_deg)} angles, {self.frequencies_hz['elastic'].shape[1]} modes>"


class EffectsResult:
    """What each effect contributes, as ``ked effects`` reports it: the peak |midspan bending
    strain| of every link with the scene's effects (``baseline``), and with each effect
    switched alone (on if the scene has it off, off if on).

    Attributes:
        links: the links' names.
        baseline: (links,) microstrain.
        effects: the effects' names, one per row (the keys of the scene's ``[effects]``).
        in_scene: whether the scene has each on.
        peaks: (rows, links) microstrain; NaN where that run has no result (``errors``).
        errors: per row, None or why that run has no result.
        cost_s: per row, the assembly time the effect adds, s (None unless ``cost=True``).
        baseline_assembly_s: the median assembly time with the scene's effects (``cost=True``).
    """

    def __init__(self, scene: Scene, raw: Dict[str, Any]) -> None:
        self.scene = scene
        self.links: Tuple[str, ...] = tuple(raw["links"])
        self.baseline = np.asarray(raw["baseline"], dtype=np.float64)
        self.baseline_assembly_s: Optional[float] = raw["baseline_assembly_s"]
        rows = raw["rows"]
        self.effects: Tuple[str, ...] = tuple(r["effect"] for r in rows)
        self.in_scene: Tuple[bool, ...] = tuple(r["in_scene"] for r in rows)
        self.errors: Tuple[Optional[str], ...] = tuple(r["error"] for r in rows)
        self.cost_s: Tuple[Optional[float], ...] = tuple(r["cost_s"] for r in rows)
        nan = [float("nan")] * len(self.links)
        self.peaks = np.asarray([r["peaks"] if r["peaks"] is not None else nan for r in rows], dtype=np.float64)

    def to_pandas(self):
        """One row per effect: ``effect``, ``in_scene``, ``switched`` (``"on"``/``"off"``),
        ``<link>_peak_ustrain``, ``<link>_change`` (relative to the baseline), ``cost_s``,
        ``error``."""
        pd = _pandas()
        rows = []
        for i, name in enumerate(self.effects):
            row = {"effect": name, "in_scene": self.in_scene[i], "switched": "off" if self.in_scene[i] else "on"}
            for j, link in enumerate(self.links):
                row[f"{link}_peak_ustrain"] = self.peaks[i, j]
                b = self.baseline[j]
                row[f"{link}_change"] = (self.peaks[i, j] - b) / b if b > 0 else float("nan")
            row["cost_s"] = self.cost_s[i]
            row["error"] = self.errors[i]
            rows.append(row)
        return pd.DataFrame(rows)

    def __repr__(self) -> str:
        return f"<ked.EffectsResult {self.scene.file!r}: {len(self.effects)} effects>"


def run(scene: Scene) -> RunResult:
    """Runs a scene to its periodic steady state by the same library function as ``ked run``
    (its scale and stiffness checks, its steady-state method, its warnings), and returns the
    steady revolution.

    Raises :class:`ked.RunError` (``kind`` ``"not_steady"``, ``"diverged"``, ``"model"``) when
    there is no result, or when ``ked run`` refuses the scene before the run (a scale out of
    range: exit 3), with the CLI's message. The GIL is released while it runs."""
    scene = _scene(scene)
    return RunResult(scene, _ked.run(scene._text, scene.file))


def modes(scene: Scene, step_deg: float = 2.0, count: int = 6) -> ModesResult:
    """The ``count`` lowest natural frequencies every ``step_deg`` degrees of crank angle, as
    ``ked modes --step-deg --count`` (same defaults). Raises :class:`ked.RunError`."""
    scene = _scene(scene)
    return ModesResult(scene, _ked.modes(scene._text, scene.file, float(step_deg), int(count)))


def effects(scene: Scene, cost: bool = False) -> EffectsResult:
    """Each effect switched alone and the scene rerun to its steady state, as ``ked effects``.
    With ``cost=True`` also the assembly time each effect adds (``ked effects``' last column:
    301 timed passes per effect, seconds of work). Raises :class:`ked.RunError` when the
    scene's own run fails; a switched run that fails is kept in ``errors``."""
    scene = _scene(scene)
    return EffectsResult(scene, _ked.effects(scene._text, scene.file, bool(cost)))
