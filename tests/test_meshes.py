"""Robots drawn with their own meshes (issue 27): the URDF's `package://` meshes found, the 3D report's
meshes clustered (same shape within a grid cell, far fewer triangles), the GIF drawing their hulls."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image

import safemotion as sm
from safemotion.library.store import Library
from safemotion.report.gif import write_gif
from safemotion.report.meshes import _triangles, clustered, coarse_visual
from safemotion.report.viewer3d import Placed
from safemotion.robot.registry import bundled


@pytest.fixture(scope="module")
def g1():
    return sm.load_robot("g1")


@settings(max_examples=40, deadline=None)
@given(
    st.integers(0, 2**31 - 1),
    st.floats(0.001, 0.2),
)
def test_clustered_mesh_stays_within_a_cell_of_the_original(seed, cell):
    rng = np.random.default_rng(seed)
    vertices = rng.uniform(-0.1, 0.1, (60, 3))
    faces = rng.integers(0, 60, (100, 3))
    points, tri = clustered(vertices, faces, cell)
    assert tri.size == 0 or (tri.min() >= 0 and tri.max() < len(points))
    # every merged point is the mean of original vertices of one grid cube: within its diagonal of each
    gap = np.linalg.norm(points[:, None] - vertices[None], axis=2).min(axis=1)
    assert np.all(gap <= cell * np.sqrt(3) + 1e-12)
    assert np.all((tri[:, 0] != tri[:, 1]) & (tri[:, 1] != tri[:, 2]) & (tri[:, 0] != tri[:, 2]))
    assert len(np.unique(np.sort(tri, axis=1), axis=0)) == len(tri)


def test_g1_meshes_resolve_and_cluster_to_a_report_sized_model(g1):
    visual = g1.visual_geometry()  # package://example-robot-data/… found above the URDF
    coarse = coarse_visual(visual)
    assert [o.name for o in coarse.geometryObjects] == [o.name for o in visual.geometryObjects]
    before = sum(o.geometry.num_tris for o in visual.geometryObjects)
    after = sum(o.geometry.num_tris for o in coarse.geometryObjects)
    assert before > 250_000 and 0 < after < before / 3
    for fine, rough in zip(visual.geometryObjects, coarse.geometryObjects):
        v = np.asarray(fine.geometry.vertices()) * np.asarray(fine.meshScale)
        w, _ = _triangles(rough.geometry)
        cell = np.ptp(v, axis=0).max() / 24
        assert np.all(w.min(axis=0) >= v.min(axis=0) - 1e-12)
        assert np.all(w.max(axis=0) <= v.max(axis=0) + 1e-12)
        assert np.all(np.abs(w.max(axis=0) - v.max(axis=0)) <= cell) and rough.meshPath == ""


def test_g1_gif_draws_the_robot(g1, tmp_path):
    lib = Library.load(bundled("g1").step_library, g1)
    motion = lib.motion("R1-L1", "swing").for_robot(g1)
    path = write_gif(g1, [Placed(motion, np.zeros(3), 0.0)], tmp_path / "g1.gif", title="G1")
    frame = np.asarray(Image.open(path).convert("RGB"), int)
    grey = np.all(np.abs(frame - [184, 189, 204]) < 80, axis=2) & (frame.std(axis=2) < 20)
    body = grey & (frame.sum(axis=2) < 650)
    assert body.sum() > 3000  # the robot's grey silhouette, not only the floor grid
