"""``ked.sweep`` on local processes and on a Dask ``LocalCluster`` of 2 workers: every point
an independent ``ked.run``, one table, failures kept as rows with their messages."""

import math

import numpy as np
import pytest

import ked

SPEEDS = ["200 rpm", "373 rpm"]
DAMPING = [0.02, 0.04]


@pytest.fixture(scope="module")
def scene(fourbar_path):
    return ked.Scene.load(fourbar_path)


def missing(x):
    return x is None or (isinstance(x, float) and math.isnan(x))  # pandas writes NaN for None


def rows_of(table):
    return table.to_dict("records") if hasattr(table, "to_dict") else table


def check_table(table, scene):
    rows = rows_of(table)
    # The grid's order, last axis fastest, and one more point that does not validate.
    assert [(r["drive.speed"], r["effects.damping_ratio"]) for r in rows[:4]] == [(s, z) for s in SPEEDS for z in DAMPING]
    good, bad = rows[:4], rows[4]
    assert all(r["ok"] and missing(r["error"]) for r in good)
    assert not bad["ok"] and "SceneError" in bad["error"] and "drive.speed" in bad["error"]
    # Each point is the run of its own scene.
    first = ked.run(scene.with_("drive.speed", SPEEDS[1]).set("effects.damping_ratio", DAMPING[0]))
    want = first.summary["peak_strains"]["output"]["bending_ustrain_max"]
    assert good[2]["output_bending_ustrain_max"] == pytest.approx(want, rel=1e-12)
    # More damping, smaller peaks; a faster crank, larger ones.
    assert good[1]["output_bending_ustrain_max"] < good[0]["output_bending_ustrain_max"]
    assert good[2]["output_bending_ustrain_max"] > good[0]["output_bending_ustrain_max"]
    return rows


def grid_with_a_bad_point(scene):
    points = ked.grid(scene, {"drive.speed": SPEEDS, "effects.damping_ratio": DAMPING})
    return points + ked.grid(scene, {"drive.speed": ["300 kg"], "effects.damping_ratio": [0.02]})


def test_sweep_on_local_processes(scene):
    table = ked.sweep(grid_with_a_bad_point(scene), max_workers=2)
    check_table(table, scene)


def test_a_grid_dict_needs_its_scene(scene):
    with pytest.raises(TypeError, match="needs the scene"):
        ked.sweep({"drive.speed": SPEEDS})
    rows = rows_of(ked.sweep({"drive.speed": ["373 rpm"]}, scene=scene, max_workers=1))
    assert len(rows) == 1 and rows[0]["ok"]


def test_a_failed_run_is_a_row_with_its_message(scene):
    stuck = scene.with_("run.steady_state", "integrate").set("run.max_revolutions", 2).set("run.steady_tolerance", 1e-14)
    rows = rows_of(ked.sweep([stuck, scene], max_workers=2))
    assert not rows[0]["ok"] and rows[0]["error"].startswith("RunError: ") and "no periodic steady state" in rows[0]["error"]
    assert rows[1]["ok"] and np.isfinite(rows[1]["output_bending_ustrain_max"])


def test_sweep_on_a_dask_local_cluster_of_two_workers(scene):
    distributed = pytest.importorskip("distributed")
    # Worker processes (processes=True): each point runs in another process, as on a real
    # cluster, and the scenes and rows cross by pickle.
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        table = ked.sweep(grid_with_a_bad_point(scene), client=client)
        workers = client.run(lambda: __import__("os").getpid())
    rows = check_table(table, scene)
    assert len(workers) == 2
    assert len(rows) == 5
