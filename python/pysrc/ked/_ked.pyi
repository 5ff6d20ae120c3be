"""Type stubs of the native module ``ked._ked`` (use the wrappers in ``ked``)."""

from typing import Dict, List, Tuple

INPUTS: List[str]

def kernel(element: str, block: str, frame: str, values: Dict[str, float]) -> Tuple[List[float], int, int]: ...
def derive_json(continuity: int, axial_continuity: int) -> str: ...
