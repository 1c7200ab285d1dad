"""Payload geometry: safe payload height and formation scale bounds (Section II-B).

The cables (length l) hang from every robot at height d to a payload of height h_0 whose
suspension points lie on a circle of radius R_s; the robots sit on the formation circle
of radius R_f. The payload's lowest point is then at (Section II-B, the payload-clearance
display; .tex label eq200, printed as the paper's second equation)

    h_p = d - h_0 - sqrt(l^2 - (R_f - R_s)^2)  >=  h_min,

and the formation may scale between R_min and l + R_s (the display after it; .tex label
eq2, printed as the third equation), with k_0 = d - h_0 - h_min and R_min = R_s if
k_0 > l, else R_s + sqrt(l^2 - k_0^2). The scale ratios of the formation-scale
constraint (:func:`.constraint_set.formation_scale_2a`) are r+ = (l + R_s)/R_f and
r- = R_min/R_f. (Eq. (1) is the unicycle kinematics, :mod:`.geometry`; these two displays
are cited by section here because their label and printed numbers differ.)
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class PayloadGeometry:
    """Results of the payload-clearance and scale-bound displays of Section II-B.

    Attributes:
        r_min_m: R_min, the smallest formation radius that keeps h_p >= h_min, m.
        r_max_m: l + R_s, the largest formation radius before the cables stretch, m.
        r_plus: r+ = (l + R_s) / R_f, dimensionless.
        r_minus: r- = R_min / R_f, dimensionless.
        h_p_m: payload clearance at the nominal radius R_f, m (nan if the cable cannot
            reach, i.e. |R_f - R_s| > l).
        k0_m: k_0 = d - h_0 - h_min, m.
        feasible: R_min <= R_f <= l + R_s and h_p >= h_min.
    """

    r_min_m: float
    r_max_m: float
    r_plus: float
    r_minus: float
    h_p_m: float
    k0_m: float
    feasible: bool


def payload_height(l: float, d: float, h0: float, R_s: float, R_f: float) -> float:
    """h_p = d - h_0 - sqrt(l^2 - (R_f - R_s)^2), m; nan if |R_f - R_s| > l.

    Paper: Section II-B
    """
    under = l * l - (R_f - R_s) ** 2
    if under < 0.0:
        return math.nan
    return d - h0 - math.sqrt(under)


def payload_geometry(l: float, d: float, h0: float, h_min: float, R_s: float,
                     R_f: float) -> PayloadGeometry:
    """R_min, l + R_s, r+, r- and h_p from the cable geometry (all lengths in metres): the
    scale bounds of Section II-B.

    Paper: Section II-B

    Args:
        l: cable length. d: attachment height on each robot. h0: payload height.
        h_min: minimum clearance of the payload above the ground.
        R_s: suspension circle radius. R_f: nominal formation circle radius.
    """
    k0 = d - h0 - h_min
    r_min = R_s if k0 > l else R_s + math.sqrt(max(l * l - k0 * k0, 0.0))
    r_max = l + R_s
    h_p = payload_height(l, d, h0, R_s, R_f)
    feasible = (r_min <= R_f <= r_max) and not math.isnan(h_p) and h_p >= h_min - 1e-12
    return PayloadGeometry(r_min_m=r_min, r_max_m=r_max, r_plus=r_max / R_f,
                           r_minus=r_min / R_f, h_p_m=h_p, k0_m=k0, feasible=feasible)


def r_plus_discrepancy(geom: PayloadGeometry, listed_r_plus: float = 1.4,
                       listed_r_minus: float = 0.3) -> str:
    """A one-line report of how the computed r+/r- compare with the paper's listed values.

    The paper's simulation (Section V-A) lists r+ = 1.4 and r- = 0.3 for l = 0.9 m,
    R_s = 0.3 m, R_f = 1 m, but (l + R_s)/R_f = 1.2. We use the computed values.
    Returns an empty string when both agree to 1e-9.
    """
    parts = []
    if abs(geom.r_plus - listed_r_plus) > 1e-9:
        parts.append(f"r+ = (l + R_s)/R_f = {geom.r_plus:.4g} from the geometry, "
                     f"the paper lists {listed_r_plus:g}; using {geom.r_plus:.4g}")
    if abs(geom.r_minus - listed_r_minus) > 1e-9:
        parts.append(f"r- = R_min/R_f = {geom.r_minus:.4g} from the geometry, "
                     f"the paper lists {listed_r_minus:g}; using {geom.r_minus:.4g}")
    return "; ".join(parts)
