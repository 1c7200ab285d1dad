"""Asset generation: deterministic, matches the committed assets/, tags decode."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from vision_transport.sim import assets, urdf


def test_rebuild_matches_committed(tmp_path):
    committed = assets.DEFAULT_ASSETS_DIR
    if not committed.is_dir():
        pytest.skip("no committed assets/ folder (installed package)")
    files = assets.build_assets(tmp_path)
    names = sorted(p.name for p in files)
    assert names == sorted(p.name for p in committed.iterdir() if p.is_file())
    for path in files:
        assert path.read_bytes() == (committed / path.name).read_bytes(), path.name


def test_build_is_deterministic(tmp_path):
    a = assets.build_assets(tmp_path / "a")
    b = assets.build_assets(tmp_path / "b")
    assert [p.read_bytes() for p in a] == [p.read_bytes() for p in b]


@pytest.mark.parametrize("tag_id", [0, 3, 586])
def test_tag_texture_decodes_with_quiet_zone(tag_id):
    img = assets.tag_texture(tag_id, px_per_module=10, quiet_modules=2)
    assert img.shape == (120, 120) and img.dtype == np.uint8
    # quiet zone white, black border one module wide inside it
    assert img[:20].min() == 255 and img[:, -20:].min() == 255
    assert img[20:30, 20:100].max() == 0
    det = cv2.aruco.ArucoDetector(
        cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_36h11))
    corners, ids, _ = det.detectMarkers(img)
    assert ids is not None and ids.ravel().tolist() == [tag_id]
    # aruco's first corner is the printed top-left, at the black square's corner
    np.testing.assert_allclose(corners[0][0][0], [20, 20], atol=1.0)


def test_bad_tag_id():
    from vision_transport.errors import VisionTransportError

    with pytest.raises(VisionTransportError):
        assets.tag_texture(587)


def test_panel_mesh_uv_orientation():
    """Seen from +x (viewer's right = +y), texture top-left (u 0, v 1) is at (-y, +z)."""
    mesh = assets.printed_panel_mesh(0.24, 0.24, 0.004, grid=(12, 12))
    uv = mesh.visual.uv
    v = np.asarray(mesh.vertices)
    front = np.isclose(v[:, 0], 0.0) & ~np.isclose(uv, 0.002).any(axis=1)
    tl = np.isclose(uv[:, 0], 0.0) & np.isclose(uv[:, 1], 1.0) & front
    br = np.isclose(uv[:, 0], 1.0) & np.isclose(uv[:, 1], 0.0) & front
    np.testing.assert_allclose(v[tl][0], [0.0, -0.12, 0.12])
    np.testing.assert_allclose(v[br][0], [0.0, 0.12, -0.12])
    # front faces point along +x
    normals = mesh.face_normals[np.isclose(mesh.triangles_center[:, 0], 0.0)]
    assert np.all(normals[:, 0] > 0.99)


def test_panel_side():
    assert assets.panel_side_m(0.16) == pytest.approx(0.24)


def test_urdfs_name_links():
    g = assets.RobotGeometry()
    leader = urdf.leader_urdf(g, 5, (6, 7))
    for name in ("base_link", "lidar_link", "tag_back", "tag_left", "tag_right"):
        assert f'<link name="{name}">' in leader
    assert "tag_panel_5.obj" in leader and "tag_panel_7.obj" in leader
    follower = urdf.follower_urdf(g)
    assert 'joint name="pan_joint" type="revolute"' in follower
    assert '<origin xyz="0.050000 0.000000 0.600000"' in follower
