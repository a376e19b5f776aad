"""Pieces of the Viser layer that can be checked without a browser."""

import numpy as np
import pytest

from app.teaching.ui.scene import ellipsoid_transforms, polyline_segments
from sdsrm.manifolds import quat_to_matrix


def test_ellipsoid_axes_match_stiffness():
    rng = np.random.default_rng(0)
    A = rng.normal(size=(5, 3, 3))
    K = A @ np.swapaxes(A, 1, 2) * 300 + 50 * np.eye(3)
    wxyz, scales = ellipsoid_transforms(K, radius=0.05, k_ref=1000.0, min_radius=0.0)
    R = quat_to_matrix(wxyz)
    rebuilt = R @ (np.eye(3) * (scales[:, None, :] / 0.05 * 1000.0)) @ np.swapaxes(R, 1, 2)
    np.testing.assert_allclose(rebuilt, K, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(np.linalg.det(R), 1.0)


def test_polyline_segments():
    segs = polyline_segments(np.arange(12.0).reshape(4, 3))
    assert segs.shape == (3, 2, 3)
    assert polyline_segments(np.zeros((1, 3))).shape == (1, 2, 3)


def test_the_robot_is_drawn_link_by_link_where_the_simulation_has_it():
    viser = pytest.importorskip("viser")

    from app.robot import load_visual_urdf
    from app.robot.simlink import SimLink
    from app.teaching.screenshot import free_port
    from app.teaching.ui.scene import RobotMeshes

    urdf = load_visual_urdf()
    sim = SimLink()
    server = viser.ViserServer(port=free_port(), verbose=False)
    try:
        robot = RobotMeshes(server, urdf)
        assert robot.links == [name for name, link in urdf.link_map.items() if link.visuals]
        poses = sim.link_poses()
        assert set(robot.links) <= set(poses)  # every drawn link is simulated
        robot.update(poses)
        for link, frame in zip(robot.links, robot.frames):
            np.testing.assert_allclose(frame.position, poses[link][0])
            np.testing.assert_allclose(frame.wxyz, poses[link][1])
        before = robot.frames[0].position.copy()
        robot.update({})  # links not given stay where they are
        np.testing.assert_allclose(robot.frames[0].position, before)
    finally:
        server.stop()
