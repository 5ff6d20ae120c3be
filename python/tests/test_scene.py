"""Scenes, runs, modes and effects from Python against the ``ked`` CLI on the same input:
the same validation (the CLI's own error messages), the same numbers as its CSV files."""

import csv
import math
import pickle
import subprocess

import numpy as np
import pytest

import ked


def cli(ked_cli, *args):
    return subprocess.run([ked_cli, *args], capture_output=True, text=True, timeout=600)


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_load_validates_and_set_changes_a_field_with_its_unit(fourbar_path):
    scene = ked.Scene.load(fourbar_path)
    assert scene.file == str(fourbar_path)
    assert scene.title.startswith("Hossne's experimental four-bar")
    assert scene.to_dict()["drive"]["speed"] == pytest.approx(373 * math.pi / 30, rel=1e-12)
    same = scene.set("drive.speed", "300 rpm")
    assert same is scene
    assert scene.to_dict()["drive"]["speed"] == pytest.approx(300 * math.pi / 30, rel=1e-12)
    # A bare number is SI; a new key makes its table.
    scene.set("drive.speed", 10.0).set("links.coupler.elements", 2)
    d = scene.to_dict()
    assert d["drive"]["speed"] == 10.0 and d["links"]["coupler"]["elements"] == 2
    # with_ leaves the original alone.
    other = scene.with_("drive.speed", "1 rpm")
    assert scene.to_dict()["drive"]["speed"] == 10.0 and other != scene


def test_set_rejects_a_bad_value_naming_the_field_and_keeps_the_scene(fourbar_path):
    scene = ked.Scene.load(fourbar_path)
    before = scene.to_toml()
    with pytest.raises(ked.SceneError) as e:
        scene.set("drive.speed", "300 kg")
    assert e.value.field == "drive.speed" and e.value.value == "'300 kg'"
    assert "drive.speed = '300 kg'" in str(e.value) and str(fourbar_path) in str(e.value)
    with pytest.raises(ked.SceneError) as e:
        scene.set("drive.sped", 1.0)
    assert e.value.field == "drive.sped" and "unknown field" in e.value.problem
    # A value of the right kind that validation refuses: its own field and value.
    with pytest.raises(ked.SceneError) as e:
        scene.set("run.min_revolutions", 0)
    assert e.value.field == "run.min_revolutions" and e.value.value == "0"
    assert "must be 1 to run.max_revolutions" in e.value.problem
    with pytest.raises(ked.SceneError, match="missing field `speed`") as e:
        scene.set("drive.speed", None)  # None removes a field, and the drive needs its speed
    assert e.value.field == "drive.speed"
    assert isinstance(e.value, ValueError) and isinstance(e.value, ked.KedError)
    assert scene.to_toml() == before


@pytest.mark.parametrize(
    "old, new, field",
    [
        ('speed = "373 rpm"', 'speed = "373 kg"', "drive.speed"),  # wrong dimension: a parse error at its line
        ('crank = "7 in"', 'crank = "-7 in"', "mechanism.crank"),  # negative length: validation
        ("[effects]", "[effects]\nwobble = true", "effects.wobble"),  # unknown key
        ('rocker = "12 in"', 'rocker = "12 kg"', "mechanism.rocker"),  # in a tagged table: the runtime finds the line
    ],
)
def test_load_errors_are_the_clis(ked_cli, fourbar_path, tmp_path, old, new, field):
    text = fourbar_path.read_text()
    assert old in text
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace(old, new, 1))
    with pytest.raises(ked.SceneError) as e:
        ked.Scene.load(bad)
    out = cli(ked_cli, "run", str(bad), "--out", str(tmp_path / "out"), "--quiet")
    assert out.returncode == 2
    assert out.stderr.strip() == f"ked: error: {e.value}"
    assert e.value.file == str(bad) and e.value.field == field
    if e.value.line is not None:
        assert new.splitlines()[-1] in bad.read_text().splitlines()[e.value.line - 1]
    assert not (tmp_path / "out").exists()


def test_from_dict_round_trips_and_validates(fourbar_path):
    scene = ked.Scene.load(fourbar_path)
    d = scene.to_dict()
    again = ked.Scene.from_dict(d, file="mine")
    assert again == scene and again.file == "mine"
    d["section"]["depth"] = "0.125 in"
    assert ked.Scene.from_dict(d).to_dict()["section"]["depth"] == pytest.approx(0.125 * 0.0254, rel=1e-12)
    d["section"]["depth"] = -1.0
    with pytest.raises(ked.SceneError) as e:
        ked.Scene.from_dict(d, file="mine")
    assert (e.value.file, e.value.field, e.value.value) == ("mine", "section.depth", "-1")
    assert str(e.value) == "mine: section.depth = -1: must be positive"
    del d["material"]
    with pytest.raises(ked.SceneError, match="missing field `material`"):
        ked.Scene.from_dict(d)
    with pytest.raises(TypeError):
        ked.Scene.from_dict([("title", "x")])


def test_scenes_and_errors_pickle(fourbar_path):
    scene = ked.Scene.load(fourbar_path).set("drive.speed", "200 rpm")
    assert pickle.loads(pickle.dumps(scene)) == scene
    try:
        scene.set("drive.speed", "fast")
    except ked.SceneError as e:
        back = pickle.loads(pickle.dumps(e))
        assert (str(back), back.field, back.value) == (str(e), e.field, e.value)


def test_run_strains_equal_the_clis_strains_csv(ked_cli, fourbar_path, tmp_path):
    # At 300 rpm (a scene changed in Python, saved for the CLI) so that the comparison is not
    # only of the bundled file.
    scene = ked.Scene.load(fourbar_path).set("drive.speed", "300 rpm")
    path = tmp_path / "scene.toml"
    scene.save(path)
    out = cli(ked_cli, "run", str(path), "--out", str(tmp_path / "run"), "--quiet")
    assert out.returncode == 0, out.stderr
    rows = read_csv(tmp_path / "run" / "strains.csv")
    result = ked.run(scene)
    k = len(result.links)
    assert result.links == ("input", "coupler", "output")
    assert len(rows) == k * len(result.crank_deg) > 1000
    assert [r["link"] for r in rows[:k]] == list(result.links)
    crank = np.array([float(r["crank_deg"]) for r in rows]).reshape(-1, k)[:, 0]
    bending = np.array([float(r["bending_ustrain"]) for r in rows]).reshape(-1, k)
    axial = np.array([float(r["axial_ustrain"]) for r in rows]).reshape(-1, k)
    # strains.csv rounds the crank angle to 1e-6 deg; the strains are written in full
    # (shortest round-trip text), and the same code on the same input gives the same numbers:
    # 1e-12 relative is room for nothing but a different floating-point schedule.
    np.testing.assert_allclose(result.crank_deg, crank, rtol=0, atol=1e-6)
    np.testing.assert_allclose(result.bending_ustrain, bending, rtol=1e-12, atol=1e-12 * np.abs(bending).max())
    np.testing.assert_allclose(result.axial_ustrain, axial, rtol=1e-12, atol=1e-12 * np.abs(axial).max())
    assert np.abs(bending[:, 2]).max() > 100  # the output link bends: a comparison of real numbers
    summary = result.summary
    assert summary["peak_strains"]["output"]["bending_ustrain_max"] == pytest.approx(bending[:, 2].max(), rel=1e-12)
    assert result.dofs.shape == (len(crank), len(result.dof_labels))
    assert result.joint_rigid.shape == (len(crank), 2, 2)
    pd = pytest.importorskip("pandas")
    frame = result.to_pandas()
    assert list(frame.columns) == ["crank_deg", "link", "bending_ustrain", "axial_ustrain"]
    np.testing.assert_allclose(frame["bending_ustrain"].to_numpy(), bending.reshape(-1), rtol=1e-12, atol=1e-9)
    assert isinstance(frame, pd.DataFrame)


def test_a_run_without_a_steady_state_raises_run_error(fourbar_path):
    scene = ked.Scene.load(fourbar_path)
    scene.set("run.steady_state", "integrate").set("run.max_revolutions", 2).set("run.steady_tolerance", 1e-14)
    with pytest.raises(ked.RunError) as e:
        ked.run(scene)
    assert e.value.kind == "not_steady" and "no periodic steady state after 2 revolutions" in str(e.value)
    assert e.value.file == str(fourbar_path)


def test_run_refuses_what_the_cli_refuses_with_its_message(ked_cli, fourbar_path, tmp_path):
    # A modulus 1e14 times steel's: no elastic mode is resolved by the step, a bar wave speed
    # beyond any solid's; `ked run` refuses it before the run (exit 3, model).
    text = fourbar_path.read_text()
    old = 'youngs_modulus = "10.3e6 psi"'
    assert old in text
    bad = tmp_path / "stiff.toml"
    bad.write_text(text.replace(old, 'youngs_modulus = "1e25 Pa"', 1))
    scene = ked.Scene.load(bad)
    with pytest.raises(ked.RunError) as e:
        ked.run(scene)
    out = cli(ked_cli, "run", str(bad), "--out", str(tmp_path / "out"), "--quiet")
    assert out.returncode == 3, out.stderr
    errors = [line for line in out.stderr.splitlines() if not line.startswith("ked: warning: ")]
    assert "\n".join(errors) == f"ked: error: {e.value}"
    assert e.value.kind == "model" and "youngs_modulus" in str(e.value)
    assert not (tmp_path / "out" / "strains.csv").exists()


def test_modes_equal_the_clis_modes_csv(ked_cli, fourbar_path, tmp_path):
    out = cli(ked_cli, "modes", str(fourbar_path), "--out", str(tmp_path / "m"), "--step-deg", "10", "--count", "3")
    assert out.returncode == 0, out.stderr
    rows = read_csv(tmp_path / "m" / "modes.csv")
    m = ked.modes(ked.Scene.load(fourbar_path), step_deg=10, count=3)
    assert m.crank_deg.shape == (36,) and m.frequencies_hz["elastic"].shape == (36, 3)
    for r in rows:
        a, j = int(round(float(r["crank_deg"]) / 10)), int(r["mode"]) - 1
        assert float(r["frequency_hz"]) == pytest.approx(m.frequencies_hz[r["variant"]][a, j], rel=1e-12)
    assert len(rows) == 2 * 36 * 3
    assert m.shapes["dynamic"].shape == (36, 3, len(m.dof_labels))
    with pytest.raises(ked.RunError) as e:
        ked.modes(ked.Scene.load(fourbar_path), count=0)
    assert e.value.kind == "argument"
    pytest.importorskip("pandas")
    assert len(m.to_pandas()) == len(rows)


def test_effects_switch_each_effect_and_rerun(fourbar_path):
    scene = ked.Scene.load(fourbar_path)
    e = ked.effects(scene)
    # ked effects integrates to the steady state (run.steady_state = "integrate") for every
    # row, the baseline too.
    peaks = ked.run(scene.with_("run.steady_state", "integrate")).peak_strains
    want = [max(abs(peaks[l]["bending_ustrain_max"]), abs(peaks[l]["bending_ustrain_min"])) for l in e.links]
    np.testing.assert_allclose(e.baseline, want, rtol=1e-12)
    assert e.effects[0] == "rigid_body_load" and "damping" in e.effects
    assert e.peaks.shape == (len(e.effects), 3)
    # The rigid-body load drives the whole response: without it the links hardly bend.
    i = e.effects.index("rigid_body_load")
    assert e.in_scene[i] and e.peaks[i, 2] < 0.1 * e.baseline[2]
    # Switching geometric stiffness off is one of the effects ked effects reports.
    g = e.effects.index("geometric_stiffness")
    assert e.in_scene[g] and e.errors[g] is None and e.peaks[g, 2] != e.baseline[2]
    assert all(c is None for c in e.cost_s)
