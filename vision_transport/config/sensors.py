"""Scenario tables of the sensors and the network: ``[camera]``, ``[tag]``,
``[lidar]``, ``[sensing]`` and ``[comms]``."""

from __future__ import annotations

import math
from dataclasses import dataclass

from vision_transport.config.fields import spec as _f
from vision_transport.control.camera_pan import CAMERA_LAWS

#: ``camera.render_mode`` values: every frame whole, or a window around the predicted tag.
RENDER_MODES = ("full", "window")


@dataclass(frozen=True)
class CameraConfig:
    """``[camera]``: the follower's pan camera and the camera-tracking law (Algorithm 2)."""

    width_px: int = _f(640, "px", "image width", lo=16, hi=4096)
    height_px: int = _f(480, "px", "image height", lo=16, hi=4096)
    hfov_deg: float = _f(70.0, "deg", "horizontal field of view", lo=1.0, hi=170.0)
    rate_hz: float = _f(10.0, "Hz", "frame rate", lo=0.0, hi=1e3, lo_open=True)
    near_m: float = _f(0.05, "m", "render near plane", lo=1e-4, hi=1e3)
    far_m: float = _f(30.0, "m", "render far plane", lo=1e-4, hi=1e4)
    delta_c_rad: float = _f(0.5, "rad", "dead zone delta_c of the tracking law", lo=0.0,
                            hi=math.pi)
    k_c: float = _f(0.2, "1/s", "tracking gain k_c", lo=0.0, hi=1e3)
    pan_rate_max_radps: float = _f(3.0, "rad/s", "pan motor rate limit", lo=0.0, hi=1e3,
                                   lo_open=True)
    pan_max_rad: float = _f(2.97, "rad", "pan angle limit |psi| (170 deg)", lo=0.0, hi=math.pi)
    mount_x_m: float = _f(0.05, "m", "pan axis ahead of the body centre", lo=-1.0, hi=1.0)
    mount_z_m: float = _f(0.60, "m", "optical centre height above the ground; above the tag, "
                          "since a level camera at the tag's height cannot tell a tag yawed "
                          "by +a from one yawed by -a at range", lo=0.01, hi=3.0)
    pixel_noise_std: float = _f(2.0, "intensity", "Gaussian image noise std (0-255 scale)",
                                lo=0.0, hi=255.0)
    render_mode: str = _f("window", "", "'window': only around the predicted tag panels, "
                          "full frame on a miss; 'full': every frame", choices=RENDER_MODES)
    window_lost_frames: int = _f(3, "frames", "full frames after this many lost in a row", lo=0,
                                  hi=100_000)
    window_margin_scale: float = _f(1.0, "", "window grows by (scale - 1) x its larger side",
                                    lo=1.0, hi=4.0)
    window_margin_px: float = _f(4.0, "px", "and by this much on every side", lo=0.0,
                                    hi=4096.0)
    window_quiet_modules: float = _f(0.5, "modules", "white border kept around the tag's "
                                     "black square before the margins (2: the whole "
                                     "panel's quiet zone)", lo=0.0, hi=2.0)
    window_sigmas: float = _f(3.0, "", "and by this many 1-sigma of the belief (position, "
                              "and heading at the panels' reach) projected to pixels",
                              lo=0.0, hi=100.0)
    cull_full_frames: bool = _f(True, "", "window mode: a full frame renders only the part "
                                "where the true geometry can put a tag panel (nothing when "
                                "none is in view); its detections are the full frame's")
    search_after_s: float = _f(1.0, "s", "with the tag lost this long the camera searches: "
                               "zig-zags around the predicted bearing with growing "
                               "amplitude (inf: never, the paper's law only)", lo=0.0,
                               hi=1e5, allow_inf=True)
    search_rate_radps: float = _f(1.0, "rad/s", "pan rate of the search sweep", lo=0.0,
                                  hi=1e3, lo_open=True)
    search_sigmas: float = _f(math.inf, "", "the search sweeps no further from the "
                              "predicted bearing than a point this many 1-sigma of the "
                              "belief's position off it (and at least most of the field "
                              "of view; inf: unbounded)", lo=0.0, hi=1e3, allow_inf=True)
    light_ambient_spread: float = _f(0.0, "", "lighting varies by seed: the ambient term "
                                     "uniform in 0.6 +- this (0: fixed)", lo=0.0, hi=0.6)
    light_diffuse_spread: float = _f(0.0, "", "... the diffuse term uniform in 0.45 +- this",
                                     lo=0.0, hi=0.45)
    light_direction_spread_rad: float = _f(0.0, "rad", "... the light's direction turned "
                                           "uniformly by +- this in azimuth and elevation",
                                           lo=0.0, hi=0.6)
    latency_s: float = _f(0.0, "s", "capture-to-control latency: a frame's measurement "
                          "reaches the estimator this much after its exposure (carried "
                          "forward with odometry and the leader's broadcast)", lo=0.0,
                          hi=2.0)
    law: str = _f("paper", "", "camera-tracking law: 'paper' (Section III-B) or "
                  "'feedforward' (plus the bearing rate predicted from the belief, the "
                  "leader's broadcast velocities and the follower's own)",
                  choices=CAMERA_LAWS)
    distortion: tuple[float, ...] = _f((0.0, 0.0, 0.0, 0.0, 0.0), "",
                                       "lens distortion k1, k2, p1, p2, k3 (OpenCV's model), "
                                       "applied to the rendered image (a wider view "
                                       "remapped); all 0: an ideal pinhole",
                                       lo=-2.0, hi=2.0, length=5)
    calibration: str = _f("", "", "camera YAML (as `calibrate` writes it) whose K and "
                          "distortion the followers' PnP uses, relative to the working "
                          "directory; '': the true ones")
    exposure_ms: float = _f(0.0, "ms", "motion blur: each image averages "
                            "camera.blur_samples renders across this exposure, the camera "
                            "and every robot moving at their velocities (0: none)",
                            lo=0.0, hi=100.0)
    blur_samples: int = _f(5, "", "renders averaged over an exposure", lo=2, hi=32)


@dataclass(frozen=True)
class TagConfig:
    """``[tag]``: the AprilTag on the leader's back."""

    family: str = _f("tag36h11", "", "tag family", choices=("tag36h11",))
    id: int = _f(0, "", "tag id on the leader's back", lo=0, hi=586)
    size_m: float = _f(0.2, "m", "edge of the tag's black square (<= 0.2: it fits on the "
                       "leader's back)", lo=0.01, hi=0.2)
    center_z_m: float = _f(0.32, "m", "height of the tag centre above the ground", lo=0.01,
                           hi=3.0)
    side_panels: bool = _f(False, "", "also carry tags on the leader's left and right sides")
    left_id: int = _f(1, "", "tag id of the left panel (with side_panels)", lo=0, hi=586)
    right_id: int = _f(2, "", "tag id of the right panel (with side_panels)", lo=0, hi=586)


#: ``lidar.method`` values: closed-form rays in the scan plane, or Bullet's for every ray.
LIDAR_METHODS = ("planar", "bullet")


@dataclass(frozen=True)
class LidarConfig:
    """``[lidar]``: the planar lidar of every robot (``method``: how its rays are cast)."""

    beams: int = _f(360, "", "beams over 360 deg", lo=4, hi=4096)
    range_m: float = _f(6.0, "m", "sensing range d_r", lo=0.1, hi=1e3, lo_open=True)
    height_m: float = _f(0.25, "m", "scan plane height (below the payload)", lo=0.01, hi=3.0)
    noise_std_m: float = _f(0.005, "m", "Gaussian range noise std", lo=0.0, hi=10.0)
    method: str = _f("planar", "", "'planar': rays against the scan plane's circles and "
                     "rectangles in closed form, Bullet only for other shapes; 'bullet': "
                     "every ray through rayTestBatch (the reference)",
                     choices=LIDAR_METHODS)
    isolated_gap_m: float = _f(0.15, "m", "the robots drop a return with no other return "
                               "within this (+ 2 r dtheta per beam apart) among the 2 beams "
                               "on either side (spurious returns; 0: keep every return)",
                               lo=0.0, hi=10.0)
    belief_margin_sigmas: float = _f(2.0, "", "a follower widens the robot filter around "
                                     "each teammate by this many 1-sigma of its own belief "
                                     "of the leader (position, plus heading times the "
                                     "teammate's distance from the leader), at most "
                                     "0.4 m; the leader widens it around each follower "
                                     "by this many of the follower's shared 1-sigma (0: "
                                     "the body radius and share age only)",
                                     lo=0.0, hi=10.0)


#: ``sensing.mode`` values: the rendered camera and noisy lidar, or exact relative poses
#: and noise-free scans (diagnosis: what is the controller's own and what perception's).
SENSING_MODES = ("camera", "ideal")


@dataclass(frozen=True)
class SensingConfig:
    """``[sensing]``: what the robots' software is given. ``"ideal"`` hands every follower
    the leader's exact relative pose on every camera frame (no rendering, no detection) and
    every robot a noise-free scan, in the same records; for diagnosis only."""

    mode: str = _f("camera", "", "'camera': rendered frames, aruco and PnP, noisy lidar; "
                   "'ideal': exact relative poses and noise-free scans", choices=SENSING_MODES)


@dataclass(frozen=True)
class CommsConfig:
    """``[comms]``: leader broadcast and follower pose sharing."""

    latency_s: float = _f(0.0, "s", "message latency", lo=0.0, hi=100.0)
    drop_rate: float = _f(0.0, "", "probability a message is lost", lo=0.0, hi=1.0)
    keepalive_s: float = _f(1.0, "s", "the leader re-sends T_l at least this often when "
                            "its velocities do not change", lo=0.0, hi=100.0, lo_open=True)
    repeat_s: float = _f(1.0, "s", "the leader sends T_l every step for this long after "
                         "its velocities last changed, so that the last sample before a "
                         "stop gets through a burst of losses (0: only on a change and "
                         "the keep-alive)", lo=0.0, hi=100.0)
    acknowledge: bool = _f(True, "", "each follower's share says the newest T_l sample it "
                           "holds, and the leader re-sends T_l every step until every "
                           "follower holds its newest")
