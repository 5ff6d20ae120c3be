"""Where the tests find the repository's scenes and the ``ked`` binary they compare with."""

import os
import pathlib
import shutil

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]
SCENES = REPO / "runtime" / "scenes"


@pytest.fixture(scope="session")
def ked_cli():
    """The ``ked`` binary: ``$KED_BIN`` (CI sets it, and then it must exist), else the
    repository's release build, else one on PATH; skipped where there is none."""
    explicit = os.environ.get("KED_BIN")
    if explicit:
        assert os.access(explicit, os.X_OK), f"KED_BIN={explicit} is not an executable"
        return explicit
    built = REPO / "target" / "release" / "ked"
    if built.exists():
        return str(built)
    found = shutil.which("ked")
    if found is None:
        pytest.skip("no ked binary (cargo build --release --bin ked, or set KED_BIN)")
    return found


@pytest.fixture(scope="session")
def fourbar_path():
    return SCENES / "hossne-fourbar.toml"
