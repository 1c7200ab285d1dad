"""URDF text of the leader and the followers, generated from their dimensions.

Link frames: x forward, y left, z up. ``base_link`` origin on the ground below the body
centre, with a collision cylinder of the body radius from the ground to
:data:`COLLISION_TOP_M` so other robots' lidar rays hit it. Leader: fixed ``tag_back``
(faces -x at ``tag_center_z_m``), optional ``tag_left``/``tag_right``. Follower:
revolute ``pan_joint`` about z at (mount_x_m, 0, mount_z_m), child ``camera_link`` whose
origin is the optical centre. Float formatting is fixed, so the text is deterministic.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from vision_transport.config import CameraConfig, FormationConfig, LidarConfig, TagConfig
from vision_transport.control.sightlines import TAG_STANDOFF_M

#: top of a robot's collision cylinder, m: above the default lidar plane (0.25 m) so robots
#: see each other in their scans.
COLLISION_TOP_M = 0.30
#: mast position along the body x axis, m.
MAST_X_M = -0.08


def _fmt(x: float) -> str:
    """Fixed float formatting for URDF text (no '-0.000000')."""
    s = f"{x:.6f}"
    return "0.000000" if s == "-0.000000" else s


def _xyz(v) -> str:
    return " ".join(_fmt(float(a)) for a in v)


@dataclass(frozen=True)
class RobotGeometry:
    """Dimensions the URDFs are generated for (defaults: the config defaults).

    Attributes:
        body_radius_m: body radius, m.
        body_top_m: top of the visual chassis, m.
        lidar_height_m: lidar scan plane height, m.
        mast_top_m: top of the visual mast (cable attachment height d), m.
        mount_x_m, mount_z_m: follower pan axis position and optical centre height, m.
        tag_size_m: tag black square edge, m.
        tag_center_z_m: tag centre height, m.
    """

    body_radius_m: float = 0.2
    body_top_m: float = 0.20
    lidar_height_m: float = 0.25
    mast_top_m: float = 1.5
    mount_x_m: float = 0.05
    mount_z_m: float = 0.60
    tag_size_m: float = 0.2
    tag_center_z_m: float = 0.32

    @classmethod
    def from_configs(cls, camera: CameraConfig, tag: TagConfig, lidar: LidarConfig,
                     formation: FormationConfig, body_radius_m: float = 0.2) -> RobotGeometry:
        return cls(body_radius_m=body_radius_m, lidar_height_m=lidar.height_m,
                   mast_top_m=formation.attach_height_m, mount_x_m=camera.mount_x_m,
                   mount_z_m=camera.mount_z_m, tag_size_m=tag.size_m,
                   tag_center_z_m=tag.center_z_m)


def _visual(mesh: str, xyz=(0, 0, 0), rpy=(0, 0, 0), scale=(1, 1, 1)) -> str:
    return (f'    <visual>\n      <origin xyz="{_xyz(xyz)}" rpy="{_xyz(rpy)}"/>\n'
            f'      <geometry><mesh filename="{mesh}" scale="{_xyz(scale)}"/></geometry>\n'
            f'    </visual>\n')


def _cyl_collision(radius: float, z0: float, z1: float) -> str:
    return (f'    <collision>\n      <origin xyz="0.000000 0.000000 {_fmt((z0 + z1) / 2)}" '
            f'rpy="0.000000 0.000000 0.000000"/>\n'
            f'      <geometry><cylinder radius="{_fmt(radius)}" length="{_fmt(z1 - z0)}"/>'
            f'</geometry>\n    </collision>\n')


_INERTIAL = ('    <inertial><mass value="0.000000"/>'
             '<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>\n')


def _link(name: str, body: str = "") -> str:
    return f'  <link name="{name}">\n{_INERTIAL}{body}  </link>\n'


def _fixed(name: str, parent: str, child: str, xyz, rpy=(0, 0, 0)) -> str:
    return (f'  <joint name="{name}" type="fixed">\n    <parent link="{parent}"/>\n'
            f'    <child link="{child}"/>\n    <origin xyz="{_xyz(xyz)}" rpy="{_xyz(rpy)}"/>\n'
            f'  </joint>\n')


def _base_link(kind: str, g: RobotGeometry) -> str:
    """Chassis, lidar puck and mast of a robot; meshes are unit-sized and scaled here."""
    r = g.body_radius_m
    body = _visual(f"{kind}_body.obj", scale=(r, r, g.body_top_m))
    body += _visual("lidar_puck.obj", xyz=(0, 0, g.lidar_height_m - 0.03))
    mast_len = max(g.mast_top_m - (g.lidar_height_m + 0.03), 0.01)
    # the mast stands behind the centre so a follower camera panned backwards is not
    # blinded by it at 5 cm
    body += _visual("mast.obj", xyz=(MAST_X_M, 0, g.lidar_height_m + 0.03),
                    scale=(1, 1, mast_len))
    body += _cyl_collision(r, 0.0, COLLISION_TOP_M)
    return _link("base_link", body)


def leader_urdf(g: RobotGeometry, back_tag_id: int,
                side_tag_ids: tuple[int, int] | None = None) -> str:
    """URDF text of the leader: body, lidar link, tag panels.

    Mesh files referenced (relative to the URDF): ``leader_body.obj``, ``lidar_puck.obj``,
    ``mast.obj`` and ``tag_panel_<id>.obj`` (see :func:`write_tag_panel`).
    """
    r = g.body_radius_m
    out = ['<?xml version="1.0"?>\n<robot name="leader">\n', _base_link("leader", g)]
    out.append(_link("lidar_link"))
    out.append(_fixed("lidar_joint", "base_link", "lidar_link", (0, 0, g.lidar_height_m)))
    off = r + TAG_STANDOFF_M
    panels = [("tag_back", back_tag_id, (-off, 0.0, g.tag_center_z_m), math.pi)]
    if side_tag_ids is not None:
        panels.append(("tag_left", side_tag_ids[0], (0.0, off, g.tag_center_z_m),
                       math.pi / 2))
        panels.append(("tag_right", side_tag_ids[1], (0.0, -off, g.tag_center_z_m),
                       -math.pi / 2))
    for name, tag_id, xyz, yaw in panels:
        out.append(_link(name, _visual(f"tag_panel_{tag_id}.obj")))
        out.append(_fixed(f"{name}_joint", "base_link", name, xyz, (0, 0, yaw)))
    out.append("</robot>\n")
    return "".join(out)


def follower_urdf(g: RobotGeometry, pan_limit_rad: float = math.pi) -> str:
    """URDF text of a follower: body, pan joint, camera link, lidar link.

    ``pan_joint`` (revolute about z, joint index 0) sits at (mount_x_m, 0, mount_z_m); the
    ``camera_link`` origin is the optical centre. The camera head is drawn behind the
    optical centre so it never occludes its own view.
    """
    out = ['<?xml version="1.0"?>\n<robot name="follower">\n', _base_link("follower", g)]
    post_len = max(g.mount_z_m - 0.03 - g.body_top_m, 0.005)
    cam = _visual("camera_head.obj")
    cam += _visual("camera_post.obj", xyz=(-0.02, 0, -0.03 - post_len), scale=(1, 1, post_len))
    out.append(_link("camera_link", cam))
    out.append(
        f'  <joint name="pan_joint" type="revolute">\n    <parent link="base_link"/>\n'
        f'    <child link="camera_link"/>\n'
        f'    <origin xyz="{_xyz((g.mount_x_m, 0, g.mount_z_m))}" rpy="{_xyz((0, 0, 0))}"/>\n'
        f'    <axis xyz="0 0 1"/>\n'
        f'    <limit lower="{_fmt(-pan_limit_rad)}" upper="{_fmt(pan_limit_rad)}" '
        f'effort="1.000000" velocity="10.000000"/>\n  </joint>\n')
    out.append(_link("lidar_link"))
    out.append(_fixed("lidar_joint", "base_link", "lidar_link", (0, 0, g.lidar_height_m)))
    out.append("</robot>\n")
    return "".join(out)


def chessboard_urdf() -> str:
    """URDF text of the calibration chessboard: one link with ``chessboard.obj``."""
    return ('<?xml version="1.0"?>\n<robot name="chessboard">\n'
            + _link("board", _visual("chessboard.obj")) + "</robot>\n")
