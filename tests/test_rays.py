"""The ray caster's boxes change nothing: its hits are the brute force's, ties included."""

import numpy as np
import trimesh

from cagegrasp.objects.rays import RayCaster, ray_hit


def test_the_caster_finds_what_every_face_would():
    mesh = trimesh.creation.icosphere(subdivisions=4, radius=0.03)  # 5120 faces: boxes used
    mesh.apply_scale([1.0, 0.7, 0.4])
    tri = np.asarray(mesh.triangles)
    caster = RayCaster(tri)
    rng = np.random.default_rng(7)
    pts, faces = trimesh.sample.sample_surface(mesh, 150, seed=3)
    inward = -mesh.face_normals[faces]
    rays = [(p + 1e-9 * n, n) for p, n in zip(pts, inward, strict=True)]
    for _ in range(150):  # from anywhere, some parallel to an axis, some missing
        d = rng.standard_normal(3)
        d[rng.integers(3)] = 0.0
        rays.append((rng.uniform(-0.06, 0.06, 3), d))
    rays.append((np.zeros(3), np.array([1.0, 0.0, 0.0])))  # through a vertex-free axis
    rays.append((np.array([0.0, 0.0, 0.1]), np.array([0.0, 0.0, -1.0])))  # onto a vertex: ties
    hits = 0
    for origin, direction in rays:
        expected = ray_hit(tri, origin, direction)
        assert caster.hit(origin, direction) == expected
        hits += expected[1] >= 0
    assert 150 < hits < len(rays)  # hits and misses both covered
