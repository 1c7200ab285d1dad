"""Pure math of the paper: numpy only; no pybullet, no cv2, no I/O."""
