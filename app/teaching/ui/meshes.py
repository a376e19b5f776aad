"""Lighter meshes for the browser: fewer meshes and fewer triangles for the Panda.

The Panda's ``.dae`` visuals are 59 meshes with about 135 000 triangles. A laptop without a
graphics card (and Chromium's software WebGL) pays for every mesh and every triangle in every
frame, so the scene draws fewer of both: :func:`merge_by_material` joins the meshes of a link that
share a material (colour), and :func:`simplify_mesh` merges the vertices that fall into one cube
of ``cell`` metres into their mean and drops the triangles that collapse. No vertex moves by more
than a cell's diagonal, so at a few millimetres the arm looks the same from where a class sees it.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import trimesh

#: Cube edge (m) within which the browser's Panda vertices are merged (0: the meshes as they are).
DISPLAY_CELL_M = 0.005


def _material_key(mesh: trimesh.Trimesh) -> tuple[Any, ...]:
    """What a material looks like (meshes with equal keys can share one)."""
    material = getattr(mesh.visual, "material", None)
    if material is None:
        return ("colour", tuple(int(c) for c in mesh.visual.main_color))
    # trimesh hashes a material by its parameters (and image): equal-looking ones are equal.
    return ("material", type(material).__name__, hash(material))


def merge_by_material(meshes: list[trimesh.Trimesh]) -> list[trimesh.Trimesh]:
    """The meshes joined into one per distinct material, in the order the materials first appear.

    Parameters
    ----------
    meshes : list of trimesh.Trimesh
        In one frame (already placed); each with a material or a uniform colour.

    Returns
    -------
    list of trimesh.Trimesh
        One mesh per material: the vertices (V, 3) and triangles (F, 3) of its meshes, in order,
        with that material.
    """
    groups: dict[tuple[Any, ...], list[trimesh.Trimesh]] = {}
    for mesh in meshes:
        groups.setdefault(_material_key(mesh), []).append(mesh)
    merged = []
    for group in groups.values():
        offsets = np.cumsum([0] + [len(m.vertices) for m in group[:-1]])
        vertices = np.concatenate([np.asarray(m.vertices, dtype=float) for m in group])
        faces = np.concatenate([np.asarray(m.faces) + off for m, off in zip(group, offsets)])
        out = trimesh.Trimesh(vertices, faces, process=False)
        _copy_look(group[0], out)
        merged.append(out)
    return merged


def _copy_look(source: trimesh.Trimesh, target: trimesh.Trimesh) -> None:
    """Give ``target`` the material (or the uniform colour) of ``source``."""
    material = getattr(source.visual, "material", None)
    if material is not None:
        target.visual = trimesh.visual.TextureVisuals(material=material)
    else:
        color = np.asarray(source.visual.main_color, dtype=np.uint8)
        target.visual = trimesh.visual.ColorVisuals(target, face_colors=np.tile(color, (len(target.faces), 1)))


def simplify_mesh(mesh: trimesh.Trimesh, cell: float) -> trimesh.Trimesh:
    """``mesh`` with its vertices clustered on a grid of ``cell`` metres (its material kept).

    Parameters
    ----------
    mesh : trimesh.Trimesh
        Vertices (V, 3) in metres, triangles (F, 3); its visual may be a material or colours.
    cell : float
        Grid spacing (m); 0 returns ``mesh`` itself.

    Returns
    -------
    trimesh.Trimesh
        Each vertex the mean of the vertices in its cell (so it stays inside their cell), the
        triangles that still have three distinct corners, each once, with their winding kept.

    Raises
    ------
    ValueError
        If ``cell`` is negative or not finite.
    """
    if not np.isfinite(cell) or cell < 0.0:
        raise ValueError(f"the cell size must be a finite length >= 0 (m), got {cell!r}")
    if cell == 0.0 or len(mesh.faces) == 0:
        return mesh
    vertices = np.asarray(mesh.vertices, dtype=float)
    keys = np.floor(vertices / cell).astype(np.int64)
    _, cluster_of = np.unique(keys, axis=0, return_inverse=True)
    cluster_of = cluster_of.reshape(-1)
    n = int(cluster_of.max()) + 1
    merged = np.zeros((n, 3))
    np.add.at(merged, cluster_of, vertices)
    merged /= np.bincount(cluster_of, minlength=n)[:, None]
    faces = cluster_of[np.asarray(mesh.faces)]
    distinct = (faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 0] != faces[:, 2])
    faces = faces[distinct]
    # One triangle once: its corners rolled to start at the smallest (the winding, and so the
    # side it faces, is kept: the two sides of a thin wall stay two triangles).
    start = np.argmin(faces, axis=1)
    rolled = faces[np.arange(len(faces))[:, None], (start[:, None] + np.arange(3)) % 3]
    _, first = np.unique(rolled, axis=0, return_index=True)
    out = trimesh.Trimesh(merged, rolled[np.sort(first)], process=False)
    _copy_look(mesh, out)
    return out
