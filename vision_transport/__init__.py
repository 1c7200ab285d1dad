"""vision_transport: perception-in-the-loop cooperative payload transport.

Implements Guan, Wang, Liu, Wang, "Low-Complexity Cooperative Payload Transportation for
Nonholonomic Mobile Robots Under Scalable Constraints" with every follower sensing the
leader through a rendered pan camera (AprilTag + PnP) and obstacles through a 2D lidar.
"""

from vision_transport.errors import ConfigError, VisionTransportError

__all__ = ["ConfigError", "VisionTransportError", "__version__"]
__version__ = "0.1.0"
