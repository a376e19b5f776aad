"""The browser's lighter meshes: vertex clustering keeps the shape within a cell, merging keeps
every triangle and its material, and the Panda is drawn with far fewer meshes and triangles."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from app.teaching.ui.meshes import DISPLAY_CELL_M, merge_by_material, simplify_mesh


def _sphere(radius: float = 0.1, color=(200, 30, 30, 255)) -> trimesh.Trimesh:
    mesh = trimesh.creation.icosphere(subdivisions=4, radius=radius)
    mesh.visual = trimesh.visual.TextureVisuals(
        material=trimesh.visual.material.PBRMaterial(baseColorFactor=color, metallicFactor=0.0)
    )
    return mesh


@pytest.mark.parametrize("cell", [0.005, 0.01, 0.02])
def test_clustering_keeps_the_shape_within_a_cell(cell):
    sphere = _sphere()
    out = simplify_mesh(sphere, cell)
    assert 0 < len(out.faces) < len(sphere.faces)
    # Every new vertex is the mean of vertices in one cell: within a cell diagonal of the surface.
    radii = np.linalg.norm(out.vertices, axis=1)
    assert np.all(np.abs(radii - 0.1) <= np.sqrt(3) * cell)
    np.testing.assert_allclose(out.bounds, sphere.bounds, atol=np.sqrt(3) * cell)
    # No triangle collapsed to an edge or a point, none twice, and each still faces outwards.
    f = out.faces
    assert np.all((f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2]))
    rolled = np.array([np.roll(t, -int(np.argmin(t))) for t in f])
    assert len(np.unique(rolled, axis=0)) == len(f)
    centroids = out.vertices[f].mean(axis=1)
    assert np.mean(np.einsum("ij,ij->i", out.face_normals, centroids) > 0) > 0.99
    assert out.visual.material is sphere.visual.material


def test_a_finer_cell_keeps_more_triangles_and_zero_keeps_the_mesh():
    sphere = _sphere()
    counts = [len(simplify_mesh(sphere, c).faces) for c in (0.02, 0.01, 0.005)]
    assert counts == sorted(counts) and counts[0] < counts[-1]
    assert simplify_mesh(sphere, 0.0) is sphere


@pytest.mark.parametrize("cell", [-0.001, float("nan"), float("inf")])
def test_a_bad_cell_is_refused(cell):
    with pytest.raises(ValueError, match="cell size"):
        simplify_mesh(_sphere(), cell)


def test_merging_joins_the_meshes_of_one_material_and_keeps_every_triangle():
    red_a, red_b = _sphere(0.1), _sphere(0.05)
    red_b.apply_translation([0.3, 0, 0])
    blue = _sphere(0.02, color=(0, 0, 255, 255))
    plain = trimesh.creation.box(extents=(0.1, 0.1, 0.1))
    plain.visual = trimesh.visual.ColorVisuals(plain, face_colors=[10, 200, 10, 255])
    merged = merge_by_material([red_a, blue, red_b, plain])
    assert len(merged) == 3  # red (two spheres), blue, the green box
    red, blue_out, green = merged
    assert len(red.faces) == len(red_a.faces) + len(red_b.faces)
    # The triangles are the same triangles in space, in order.
    np.testing.assert_allclose(red.vertices[red.faces], np.concatenate([red_a.triangles, red_b.triangles]))
    np.testing.assert_allclose(blue_out.triangles, blue.triangles)
    assert tuple(green.visual.main_color) == (10, 200, 10, 255)
    assert red.visual.material is red_a.visual.material
    assert blue_out.visual.material is blue.visual.material


def test_the_panda_is_drawn_with_fewer_meshes_and_triangles_in_the_same_place():
    viser = pytest.importorskip("viser")
    from app.robot import load_visual_urdf
    from app.teaching.screenshot import free_port
    from app.teaching.ui.scene import RobotMeshes

    urdf = load_visual_urdf()
    graph = urdf.scene.graph
    server = viser.ViserServer(port=free_port(), verbose=False)
    drawn: list[tuple[str, trimesh.Trimesh]] = []
    add = server.scene.add_mesh_trimesh
    server.scene.add_mesh_trimesh = lambda name, mesh, **kw: drawn.append((name, mesh)) or add(name, mesh, **kw)
    try:
        robot = RobotMeshes(server, urdf)
    finally:
        server.stop()
    n_faces = sum(len(g.faces) for g in (urdf.scene.geometry[graph[n][1]] for n in graph.nodes_geometry))
    assert len(drawn) < len(graph.nodes_geometry) / 2
    assert sum(len(m.faces) for _, m in drawn) < 0.5 * n_faces
    for link in robot.links:
        # The link's triangles, drawn, cover the same box as its meshes in the URDF.
        parts = [m for name, m in drawn if name.startswith(f"/robot/{link}/")]
        ours = trimesh.util.concatenate(parts).bounds
        theirs = []
        for node in graph.nodes_geometry:
            if graph.transforms.parents[node] == link:
                local, geometry = graph.get(frame_to=node, frame_from=link)
                theirs.append(urdf.scene.geometry[geometry].copy().apply_transform(local).bounds)
        box = np.array([np.min([b[0] for b in theirs], axis=0), np.max([b[1] for b in theirs], axis=0)])
        np.testing.assert_allclose(ours, box, atol=np.sqrt(3) * DISPLAY_CELL_M)
