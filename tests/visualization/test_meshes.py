"""Why wbc reads Collada itself, and the per-file mesh cache.

meshes.py keeps a small Collada reader. The two loaders that could replace it both get the
iCub meshes wrong, and the first test checks exactly that. If it fails, a dependency now
reads these files right, and the reader can go.
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from wbc.visualization import robot_visuals
from wbc.visualization.meshes import _load_cached, clear_mesh_cache, load_mesh_file, read_collada


def _foot(icub):
    (gobj,) = [g for g in icub.visual_model.geometryObjects if g.meshPath.endswith("l_foot.dae")]
    model, data = icub.model, icub.model.createData()
    pin.forwardKinematics(model, data, icub.q0)
    return gobj, data.oMi[gobj.parentJoint] * gobj.placement


def _world_extent(vertices, placement):
    return np.ptp(np.asarray(vertices, dtype=float) @ placement.rotation.T, axis=0)


def test_reader_puts_the_foot_along_its_sole_and_the_alternatives_do_not(icub):
    """The l_foot mesh must lie along the l_sole contact rectangle (0.156 m along world x at
    q0, robots/icub.toml); the file is Y-up (``<up_axis>Y_UP``)."""
    gobj, placement = _foot(icub)
    sole = icub.contact("l_sole")
    length = sole.x_range[1] - sole.x_range[0]
    scale = np.asarray(gobj.meshScale)
    ours = _world_extent(read_collada(gobj.meshPath).vertices * scale, placement)
    # mesh length vs rectangle: the mesh is the shell around the sole, 1 mm on either side
    assert abs(ours[0] - length) < 2e-3 and ours[1] < 0.5 * length
    # 1) coal's BVHModel (loaded by assimp for Pinocchio): the foot lies along world y
    geometry = gobj.geometry
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # BVHModel.vertices(i)
        coal = np.array([geometry.vertices(i) for i in range(geometry.num_vertices)])
    theirs = _world_extent(coal, placement)
    assert abs(theirs[1] - length) < 2e-3 and theirs[0] < 0.5 * length
    # 2) trimesh + pycollada ignore <up_axis>: the file's y (up) stays y
    trimesh = pytest.importorskip("trimesh")
    pytest.importorskip("collada")
    scene = trimesh.load(gobj.meshPath)
    if isinstance(scene, trimesh.Scene):  # to_geometry from trimesh 4.5 on, dump before
        mesh = scene.to_geometry() if hasattr(scene, "to_geometry") else scene.dump(True)
    else:
        mesh = scene
    raw = np.ptp(np.asarray(mesh.vertices), axis=0)
    z_up = np.ptp(read_collada(gobj.meshPath).vertices, axis=0)
    np.testing.assert_allclose(raw[[0, 2, 1]], z_up, atol=1e-6)  # y and z swapped
    assert abs(raw[2] - z_up[2]) > 0.05  # (a real swap: the extents differ by 9.6 cm)


def test_second_load_reads_no_file(icub, tmp_path):
    """A second viewer of the same robot takes every mesh from the cache; a file that changed
    on disk is read again."""
    clear_mesh_cache()
    robot_visuals(icub)
    first = _load_cached.cache_info()
    assert first.misses > 0
    robot_visuals(icub)
    second = _load_cached.cache_info()
    assert second.misses == first.misses and second.hits >= first.hits + first.misses
    gobj, _ = _foot(icub)
    copy = tmp_path / "foot.dae"
    copy.write_bytes(Path(gobj.meshPath).read_bytes())
    mesh = load_mesh_file(copy)
    assert load_mesh_file(copy) is mesh
    stat = copy.stat()
    os.utime(copy, ns=(stat.st_atime_ns, stat.st_mtime_ns + 1_000_000_000))
    assert load_mesh_file(copy) is not mesh
