"""Pieces of the Viser layer that can be checked without a browser."""

import numpy as np
import pytest

from app.ui.scene import ellipsoid_transforms, polyline_segments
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


def test_fast_robot_poser_matches_viser_urdf():
    viser = pytest.importorskip("viser")
    from viser.extras import ViserUrdf

    from app.screenshot import free_port
    from app.sim import load_visual_urdf
    from app.ui.scene import RobotPoser

    urdf = load_visual_urdf()
    server = viser.ViserServer(port=free_port(), verbose=False)
    try:
        robot = ViserUrdf(server, urdf, root_node_name="/robot")
        poser = RobotPoser(robot, urdf)
        cfg = np.array([0.3, -0.5, 0.2, -2.0, 0.4, 1.5, 0.7, 0.02])
        poser.update(cfg)
        fast = [(f.position.copy(), f.wxyz.copy()) for f in robot._joint_frames]
        robot.update_cfg(cfg)
        ref = [(f.position.copy(), f.wxyz.copy()) for f in robot._joint_frames]
        for (pa, qa), (pb, qb) in zip(fast, ref):
            np.testing.assert_allclose(pa, pb, atol=1e-12)
            assert min(np.abs(qa - qb).max(), np.abs(qa + qb).max()) < 1e-12
    finally:
        server.stop()
