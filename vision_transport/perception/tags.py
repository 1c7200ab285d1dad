"""AprilTag (tag36h11) detection with OpenCV's ``cv2.aruco.ArucoDetector``.

The detector returns :class:`vision_transport.records.TagDetection` records whose corners
are in aruco order (top-left, top-right, bottom-right, bottom-left of the tag as printed),
which is the order :mod:`vision_transport.perception.pose` hands to SOLVEPNP_IPPE_SQUARE.

Corner refinement was chosen by measurement (``vision_transport.eval.sensing
.compare_corner_refinements``, PyBullet-rendered frames of the leader's tag panel, 640x480,
hfov 70 deg, tag 0.16 m, range 0.8-4 m, tilt <= 60 deg, seed 0; see the module docstring of
:mod:`vision_transport.eval.sensing` for the full table). ``DEFAULT_REFINEMENT`` is the
method with the best position/heading accuracy at an affordable cost; the numbers are
recorded next to the constant below.
"""

from __future__ import annotations

import time
from collections.abc import Iterable

import cv2
import numpy as np

from vision_transport.records import TagDetection

#: Corner refinement methods by name (the values of ``cornerRefinementMethod``).
REFINEMENTS: dict[str, int] = {
    "none": cv2.aruco.CORNER_REFINE_NONE,
    "subpix": cv2.aruco.CORNER_REFINE_SUBPIX,
    "apriltag": cv2.aruco.CORNER_REFINE_APRILTAG,
}

#: Default corner refinement; chosen from the measurement recorded in
#: :mod:`vision_transport.eval.sensing` (see its docstring for the numbers).
DEFAULT_REFINEMENT = "subpix"

#: Families this module can decode, by :class:`vision_transport.config.TagConfig` name.
FAMILIES: dict[str, int] = {"tag36h11": cv2.aruco.DICT_APRILTAG_36h11}


def make_detector_parameters(refinement: str = DEFAULT_REFINEMENT) -> cv2.aruco.DetectorParameters:
    """Detector parameters used by :class:`TagDetector`.

    Args:
        refinement: a key of :data:`REFINEMENTS`.

    Returns:
        ``cv2.aruco.DetectorParameters`` with OpenCV's defaults except the corner
        refinement method.

    Raises:
        ValueError: unknown refinement name.
    """
    if refinement not in REFINEMENTS:
        raise ValueError(f"unknown corner refinement {refinement!r}; "
                         f"valid: {', '.join(REFINEMENTS)}")
    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = REFINEMENTS[refinement]
    return params


class TagDetector:
    """Finds tag36h11 markers in RGB or grey images.

    The detector object is created once (it holds no per-frame state in OpenCV's API)
    and reused for every frame.

    Args:
        family: tag family name (only ``tag36h11``).
        allowed_ids: ids to report; others are dropped (a decoded id that is not on any
            robot is a false positive). ``None`` reports every id.
        refinement: corner refinement, a key of :data:`REFINEMENTS`.
        params: optional ready-made ``cv2.aruco.DetectorParameters`` (overrides
            ``refinement``).

    Raises:
        ValueError: unknown family or refinement.
    """

    def __init__(self, family: str = "tag36h11", allowed_ids: Iterable[int] | None = None,
                 refinement: str = DEFAULT_REFINEMENT,
                 params: cv2.aruco.DetectorParameters | None = None) -> None:
        if family not in FAMILIES:
            raise ValueError(f"unknown tag family {family!r}; valid: {', '.join(FAMILIES)}")
        self.family = family
        self.refinement = refinement
        self.allowed_ids = None if allowed_ids is None else frozenset(int(i) for i in allowed_ids)
        dictionary = cv2.aruco.getPredefinedDictionary(FAMILIES[family])
        if params is None:
            params = make_detector_parameters(refinement)
        self._detector = cv2.aruco.ArucoDetector(dictionary, params)

    def detect(self, image: np.ndarray) -> list[TagDetection]:
        """Detect tags in one image.

        Args:
            image: uint8, shape (H, W, 3) in RGB order (as in ``records.Frame.rgb``) or
                (H, W) grey.

        Returns:
            One :class:`TagDetection` per accepted marker, sorted by tag id; empty list if
            none. ``detect_ms`` is the wall time of the whole call (colour conversion
            included), the same value on every detection of the frame.
        """
        t0 = time.perf_counter()
        gray = cv2.cvtColor(image, cv2.COLOR_RGB2GRAY) if image.ndim == 3 else image
        corners, ids, _rejected = self._detector.detectMarkers(gray)
        ms = (time.perf_counter() - t0) * 1e3
        if ids is None:
            return []
        out = []
        for c, i in zip(corners, ids.ravel(), strict=True):
            tag_id = int(i)
            if self.allowed_ids is not None and tag_id not in self.allowed_ids:
                continue
            out.append(TagDetection(tag_id=tag_id,
                                    corners_px=np.asarray(c, dtype=np.float64).reshape(4, 2),
                                    detect_ms=ms))
        out.sort(key=lambda d: d.tag_id)
        return out


def tag_center_px(detection: TagDetection) -> np.ndarray:
    """Image of the tag centre: intersection of the diagonals, shape (2,), px.

    The diagonal intersection is the projective image of the square's centre (the corner
    mean is not, under perspective).
    """
    c = detection.corners_px
    p0, p1, p2, p3 = (np.append(c[k], 1.0) for k in range(4))
    x = np.cross(np.cross(p0, p2), np.cross(p1, p3))
    if abs(x[2]) < 1e-12:
        return c.mean(axis=0)
    return x[:2] / x[2]
