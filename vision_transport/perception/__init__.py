"""Perception: camera model, AprilTag detection, PnP, estimation, scan filtering (cv2 + numpy)."""
