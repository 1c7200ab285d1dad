"""Builds the simulator's assets: tag and chessboard textures, textured meshes, URDFs.

Everything is generated from code, deterministically (no timestamps, fixed float
formatting, PNGs written by cv2), so ``python -m vision_transport.sim.assets [OUT_DIR]``
rebuilds the committed ``assets/`` folder byte for byte. :class:`vision_transport.sim.world.World`
calls the same functions to write the URDF variants its configuration needs (tag id and
size, mount heights, body radii) into a temporary folder, so an installed package does not
depend on the repository's ``assets/``.

Geometry conventions (link frames: x forward, y left, z up):

- Tag panel mesh ``tag_panel_<size>.obj``: the printed face lies in the link's y-z plane
  at x = 0 and faces +x; a thin white backing goes to x = -thickness. Seen from +x (the
  viewer's right is +y) the tag reads as printed: texture row 0 at +z, column 0 at -y,
  not mirrored. The tag's black square has edge ``size_m`` and is centred on the link
  origin; the white quiet zone is ``quiet_modules`` modules wide (a tag36h11 black square
  is 8 modules: 6 data + 1 black border each side).
- Leader: link ``tag_back`` (fixed, faces -x of the leader at height ``center_z_m``,
  ``-(radius + 0.01)`` behind the centre); optional ``tag_left`` (faces +y) and
  ``tag_right`` (faces -y).
- Follower: revolute joint ``pan_joint`` about z at (mount_x_m, 0, mount_z_m), child link
  ``camera_link`` whose origin is the optical centre (its x axis is the optical axis at
  psi = 0); fixed ``lidar_link`` at (0, 0, lidar height).
- Both robots: ``base_link`` origin on the ground below the body centre; a collision
  cylinder of the body radius from the ground to ``COLLISION_TOP_M`` so other robots'
  lidar rays hit it; a visual mast to the cable attachment height.
- Chessboard ``chessboard.obj``: printed face at x = 0 facing +x like the tag panel,
  centred on the board's inner-corner grid.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import trimesh
from trimesh.exchange.obj import export_obj

from vision_transport.errors import VisionTransportError
from vision_transport.sim.urdf import RobotGeometry, chessboard_urdf, follower_urdf, leader_urdf

#: tag36h11: 6x6 data modules + a 1-module black border = 8 modules across the black square.
TAG_MODULES = 8
#: default white quiet zone around the black square, modules (>= 1 is required to decode).
QUIET_MODULES = 2
#: texture pixels per tag module.
PX_PER_MODULE = 24
#: tag panel thickness, m.
PANEL_THICKNESS_M = 0.004
#: chessboard defaults: inner corners (columns, rows), square edge (m), texture px/square.
CHESSBOARD_INNER = (9, 6)
CHESSBOARD_SQUARE_M = 0.04
CHESSBOARD_PX_PER_SQUARE = 64

_ROOT = Path(__file__).resolve().parents[2]
#: the repository's committed assets folder (may not exist in an installed package).
DEFAULT_ASSETS_DIR = _ROOT / "assets"

_BODY_COLOURS = {"leader": (200, 60, 40), "follower": (40, 90, 200)}


# ---------------------------------------------------------------------------------------
# Textures


def tag_texture(tag_id: int, px_per_module: int = PX_PER_MODULE,
                quiet_modules: int = QUIET_MODULES) -> np.ndarray:
    """The printed tag36h11 ``tag_id``: black square plus a white quiet zone.

    Returns:
        Grey image, uint8, shape (S, S) with ``S = (8 + 2 * quiet_modules) * px_per_module``;
        row 0 is the top of the printed tag.
    """
    if not 0 <= tag_id <= 586:
        raise VisionTransportError(f"tag36h11 id must be in 0..586, got {tag_id}")
    if quiet_modules < 1:
        raise VisionTransportError("the quiet zone must be at least one module wide")
    dictionary = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_36h11)
    side = TAG_MODULES * px_per_module
    marker = cv2.aruco.generateImageMarker(dictionary, int(tag_id), side, borderBits=1)
    pad = quiet_modules * px_per_module
    return cv2.copyMakeBorder(marker, pad, pad, pad, pad, cv2.BORDER_CONSTANT, value=255)


def chessboard_texture(inner: tuple[int, int] = CHESSBOARD_INNER,
                       px_per_square: int = CHESSBOARD_PX_PER_SQUARE,
                       margin_squares: int = 1) -> np.ndarray:
    """A chessboard with ``inner = (cols, rows)`` inner corners and a white margin.

    Returns:
        Grey image, uint8, shape ((rows + 1 + 2 m) * px, (cols + 1 + 2 m) * px); the
        top-left square is black.
    """
    cols, rows = inner
    nx, ny = cols + 1, rows + 1
    board = np.full(((ny + 2 * margin_squares) * px_per_square,
                     (nx + 2 * margin_squares) * px_per_square), 255, dtype=np.uint8)
    for j in range(ny):
        for i in range(nx):
            if (i + j) % 2 == 0:
                r0 = (j + margin_squares) * px_per_square
                c0 = (i + margin_squares) * px_per_square
                board[r0:r0 + px_per_square, c0:c0 + px_per_square] = 0
    return board


def _swatch_texture(colour: tuple[int, int, int]) -> np.ndarray:
    """16x32 RGB texture: left half ``colour``, right half white (a heading marker)."""
    img = np.full((16, 32, 3), 255, dtype=np.uint8)
    img[:, :16] = colour
    return img


#: UV centres of the two swatch cells.
_UV_BODY = (0.25, 0.5)
_UV_WHITE = (0.75, 0.5)


def _write_png(path: Path, image: np.ndarray) -> None:
    """Write an RGB (or grey) image as PNG with cv2 (deterministic bytes)."""
    if image.ndim == 3:
        image = cv2.cvtColor(image, cv2.COLOR_RGB2BGR)
    if not cv2.imwrite(str(path), image, [cv2.IMWRITE_PNG_COMPRESSION, 9]):
        raise VisionTransportError(f"cannot write {path}")


# ---------------------------------------------------------------------------------------
# Meshes


@dataclass
class _MeshBuilder:
    """Collects faces with per-corner UVs; vertices are never merged (UV seams stay)."""

    def __post_init__(self) -> None:
        self.vertices: list[tuple[float, float, float]] = []
        self.uvs: list[tuple[float, float]] = []
        self.faces: list[tuple[int, int, int]] = []

    def tri(self, pts, uvs) -> None:
        """One triangle, corners counter-clockwise seen from outside."""
        n = len(self.vertices)
        self.vertices.extend(tuple(map(float, p)) for p in pts)
        self.uvs.extend(tuple(map(float, t)) for t in uvs)
        self.faces.append((n, n + 1, n + 2))

    def quad(self, pts, uvs) -> None:
        """A planar quad a-b-c-d, counter-clockwise seen from outside."""
        a, b, c, d = pts
        ta, tb, tc, td = uvs
        self.tri((a, b, c), (ta, tb, tc))
        self.tri((a, c, d), (ta, tc, td))

    def mesh(self) -> trimesh.Trimesh:
        m = trimesh.Trimesh(vertices=np.array(self.vertices), faces=np.array(self.faces),
                            process=False)
        m.visual = trimesh.visual.TextureVisuals(uv=np.array(self.uvs))
        return m


def _box_faces(mb: _MeshBuilder, lo, hi, uv_of_face) -> None:
    """Add the six faces of an axis-aligned box; ``uv_of_face(name)`` gives 4 UVs or None."""
    x0, y0, z0 = lo
    x1, y1, z1 = hi
    faces = {
        "+x": [(x1, y0, z1), (x1, y0, z0), (x1, y1, z0), (x1, y1, z1)],
        "-x": [(x0, y1, z1), (x0, y1, z0), (x0, y0, z0), (x0, y0, z1)],
        "+y": [(x1, y1, z1), (x1, y1, z0), (x0, y1, z0), (x0, y1, z1)],
        "-y": [(x0, y0, z1), (x0, y0, z0), (x1, y0, z0), (x1, y0, z1)],
        "+z": [(x0, y0, z1), (x1, y0, z1), (x1, y1, z1), (x0, y1, z1)],
        "-z": [(x0, y1, z0), (x1, y1, z0), (x1, y0, z0), (x0, y0, z0)],
    }
    for name, pts in faces.items():
        # each list goes top-left, bottom-left, bottom-right, top-right seen from outside,
        # which is counter-clockwise; a face whose UVs are None is left out
        uvs = uv_of_face(name)
        if uvs is not None:
            mb.quad(pts, uvs)


def printed_panel_mesh(width_m: float, height_m: float, thickness_m: float,
                       grid: tuple[int, int] = (1, 1)) -> trimesh.Trimesh:
    """A thin box whose +x face carries the whole texture, read correctly from +x.

    The face spans y in [-width/2, width/2], z in [-height/2, height/2] at x = 0 and is
    split into ``grid = (columns, rows)`` quads: TinyRenderer interpolates UVs affinely in
    screen space (no perspective correction), so a tilted two-triangle quad would warp
    the texture; with the grid on the texture's feature lines (tag modules, chessboard
    squares) every tag corner and chessboard corner is a mesh vertex and lands exactly
    where the pinhole projects it. Every other face maps to the texture's top-left corner
    (white quiet zone or margin). OBJ UVs have v up: texture row 0 (top) is v = 1.
    """
    w, h = width_m / 2.0, height_m / 2.0
    corner = (0.002, 0.998)
    mb = _MeshBuilder()
    _box_faces(mb, (-thickness_m, -w, -h), (0.0, w, h),
               lambda name: None if name == "+x" else (corner,) * 4)
    nu, nv = grid
    for j in range(nv):  # rows from the top (+z)
        for i in range(nu):  # columns from the left (-y, seen from +x)
            u0, u1 = i / nu, (i + 1) / nu
            t0, t1 = j / nv, (j + 1) / nv
            y0, y1 = -w + 2 * w * u0, -w + 2 * w * u1
            z0, z1 = h - 2 * h * t0, h - 2 * h * t1
            mb.quad(((0.0, y0, z0), (0.0, y0, z1), (0.0, y1, z1), (0.0, y1, z0)),
                    ((u0, 1 - t0), (u0, 1 - t1), (u1, 1 - t1), (u1, 1 - t0)))
    return mb.mesh()


def cylinder_mesh(radius_m: float, z0_m: float, z1_m: float, segments: int = 32,
                  marker_deg: float | None = 25.0) -> trimesh.Trimesh:
    """A z-axis cylinder textured from the swatch: body colour, white towards +x.

    Side segments within ``marker_deg`` of +x and the top cap's front wedge are white (a
    heading marker); pass None for a plain cylinder.
    """
    mb = _MeshBuilder()
    for k in range(segments):
        a0 = 2.0 * math.pi * k / segments
        a1 = 2.0 * math.pi * (k + 1) / segments
        mid = math.degrees(math.atan2(math.sin((a0 + a1) / 2), math.cos((a0 + a1) / 2)))
        uv = _UV_WHITE if marker_deg is not None and abs(mid) < marker_deg else _UV_BODY
        p0 = (radius_m * math.cos(a0), radius_m * math.sin(a0))
        p1 = (radius_m * math.cos(a1), radius_m * math.sin(a1))
        mb.quad(((p0[0], p0[1], z1_m), (p0[0], p0[1], z0_m), (p1[0], p1[1], z0_m),
                 (p1[0], p1[1], z1_m)), (uv, uv, uv, uv))
        mb.tri(((0.0, 0.0, z1_m), (p0[0], p0[1], z1_m), (p1[0], p1[1], z1_m)), (uv, uv, uv))
        mb.tri(((0.0, 0.0, z0_m), (p1[0], p1[1], z0_m), (p0[0], p0[1], z0_m)),
               (_UV_BODY, _UV_BODY, _UV_BODY))
    return mb.mesh()


def box_mesh(lo, hi) -> trimesh.Trimesh:
    """An axis-aligned box in the swatch's body colour, the +x face white."""
    mb = _MeshBuilder()
    _box_faces(mb, lo, hi, lambda n: (_UV_WHITE,) * 4 if n == "+x" else (_UV_BODY,) * 4)
    return mb.mesh()


def _write_obj(path: Path, mesh: trimesh.Trimesh, texture_name: str) -> None:
    """Write ``mesh`` as OBJ (via trimesh) plus an MTL naming ``texture_name``.

    trimesh's OBJ text is deterministic with ``header=None``; its own MTL/PNG are dropped
    and a fixed MTL is written instead (white diffuse so the texture shows unaltered).
    """
    mtl_name = path.with_suffix(".mtl").name
    text, _ = export_obj(mesh, include_normals=False, include_color=False,
                         include_texture=True, return_texture=True, write_texture=False,
                         mtl_name=mtl_name, header=None, digits=6)
    material = path.stem
    lines = []
    for line in text.splitlines():
        if line.startswith("usemtl"):
            line = f"usemtl {material}"
        lines.append(line)
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    path.with_suffix(".mtl").write_text(
        f"newmtl {material}\nKa 1.000000 1.000000 1.000000\nKd 1.000000 1.000000 1.000000\n"
        f"Ks 0.000000 0.000000 0.000000\nNs 1.000000\nillum 1\nmap_Kd {texture_name}\n",
        encoding="utf-8")


# ---------------------------------------------------------------------------------------
# Tag panels


def panel_side_m(tag_size_m: float, quiet_modules: float = QUIET_MODULES) -> float:
    """Edge of a tag panel (black square plus quiet zone), m."""
    return tag_size_m * (TAG_MODULES + 2 * quiet_modules) / TAG_MODULES


# ---------------------------------------------------------------------------------------
# Writers


def write_tag_panel(out_dir: Path, tag_id: int, tag_size_m: float,
                    quiet_modules: int = QUIET_MODULES) -> Path:
    """Write ``tag36h11_<id>.png`` and ``tag_panel_<id>.obj/.mtl``; returns the OBJ path."""
    out_dir = Path(out_dir)
    png = f"tag36h11_{tag_id}.png"
    _write_png(out_dir / png, tag_texture(tag_id, quiet_modules=quiet_modules))
    side = panel_side_m(tag_size_m, quiet_modules)
    obj = out_dir / f"tag_panel_{tag_id}.obj"
    n = TAG_MODULES + 2 * quiet_modules
    _write_obj(obj, printed_panel_mesh(side, side, PANEL_THICKNESS_M, (n, n)), png)
    return obj


def write_chessboard(out_dir: Path, inner: tuple[int, int] = CHESSBOARD_INNER,
                     square_m: float = CHESSBOARD_SQUARE_M) -> Path:
    """Write ``chessboard.png``/``.obj``/``.mtl``/``.urdf``; returns the URDF path.

    The printed face is centred on the inner-corner grid (odd squares counts keep the
    grid centred on the board).
    """
    out_dir = Path(out_dir)
    tex = chessboard_texture(inner)
    _write_png(out_dir / "chessboard.png", tex)
    ppsq = CHESSBOARD_PX_PER_SQUARE
    width_m = tex.shape[1] / ppsq * square_m
    height_m = tex.shape[0] / ppsq * square_m
    grid = (tex.shape[1] // ppsq, tex.shape[0] // ppsq)
    _write_obj(out_dir / "chessboard.obj", printed_panel_mesh(width_m, height_m, 0.003, grid),
               "chessboard.png")
    urdf = chessboard_urdf()
    path = out_dir / "chessboard.urdf"
    path.write_text(urdf, encoding="utf-8")
    return path


def write_common_meshes(out_dir: Path) -> None:
    """Write the meshes shared by every robot variant (unit-sized, scaled in the URDFs)."""
    out_dir = Path(out_dir)
    for kind, colour in _BODY_COLOURS.items():
        _write_png(out_dir / f"{kind}_swatch.png", _swatch_texture(colour))
        # unit radius, unit height from z = 0.03 (wheels clearance) scaled by body_top
        _write_obj(out_dir / f"{kind}_body.obj", cylinder_mesh(1.0, 0.15, 1.0),
                   f"{kind}_swatch.png")
    _write_png(out_dir / "dark_swatch.png", _swatch_texture((40, 40, 40)))
    _write_png(out_dir / "payload_swatch.png", _swatch_texture((230, 180, 30)))
    _write_obj(out_dir / "lidar_puck.obj", cylinder_mesh(0.04, 0.0, 0.06, 16, None),
               "dark_swatch.png")
    _write_obj(out_dir / "mast.obj", cylinder_mesh(0.012, 0.0, 1.0, 12, None),
               "dark_swatch.png")
    _write_obj(out_dir / "camera_head.obj", box_mesh((-0.05, -0.03, -0.025), (0.0, 0.03, 0.025)),
               "dark_swatch.png")
    _write_obj(out_dir / "camera_post.obj", cylinder_mesh(0.01, 0.0, 1.0, 12, None),
               "dark_swatch.png")
    # unit-radius, unit-height payload disc, scaled to R_s and h_0 by the world
    _write_obj(out_dir / "payload.obj", cylinder_mesh(1.0, -0.5, 0.5, 32, None),
               "payload_swatch.png")


def write_robot_assets(out_dir: Path, g: RobotGeometry, back_tag_id: int,
                       side_tag_ids: tuple[int, int] | None = None,
                       pan_limit_rad: float = math.pi) -> tuple[Path, Path]:
    """Write the meshes, tag panels and the two URDFs for one configuration.

    Returns:
        (leader URDF path, follower URDF path).
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    write_common_meshes(out_dir)
    ids = [back_tag_id] + (list(side_tag_ids) if side_tag_ids else [])
    for tag_id in ids:
        write_tag_panel(out_dir, tag_id, g.tag_size_m)
    leader = out_dir / ("leader.urdf" if side_tag_ids is None else "leader_3tags.urdf")
    leader.write_text(leader_urdf(g, back_tag_id, side_tag_ids), encoding="utf-8")
    follower = out_dir / "follower.urdf"
    follower.write_text(follower_urdf(g, pan_limit_rad), encoding="utf-8")
    return leader, follower


#: tag ids whose panels are committed (back tag 0, side tags 1 and 2, a spare 3).
COMMITTED_TAG_IDS = (0, 1, 2, 3)


def build_assets(out_dir: Path = DEFAULT_ASSETS_DIR) -> list[Path]:
    """Rebuild the committed asset set (config defaults) into ``out_dir``.

    Returns:
        Sorted list of the files written.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    g = RobotGeometry()
    write_robot_assets(out_dir, g, 0, None)
    write_robot_assets(out_dir, g, 0, (1, 2))
    for tag_id in COMMITTED_TAG_IDS:
        write_tag_panel(out_dir, tag_id, g.tag_size_m)
    write_chessboard(out_dir)
    return sorted(p for p in out_dir.iterdir() if p.is_file())


def main(argv: list[str] | None = None) -> int:
    """``python -m vision_transport.sim.assets [OUT_DIR]``."""
    args = sys.argv[1:] if argv is None else argv
    out = Path(args[0]) if args else DEFAULT_ASSETS_DIR
    files = build_assets(out)
    sys.stdout.write(f"wrote {len(files)} files to {out}\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
