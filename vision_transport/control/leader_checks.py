"""Section III-A's condition on Algorithm 1's constants (:mod:`.leader`), reported by the
scenario loader (:func:`vision_transport.config.control_params.scenario_warnings`)."""

from __future__ import annotations

__all__ = ["check_leader_params"]


def check_leader_params(v_tilde: float, omega_tilde: float, d_o: float, d_t: float,
                        d_r: float, v_bar: float | None = None,
                        omega_bar: float | None = None) -> list[str]:
    """Check v~/w~ < d_o < d_t - 2 v~/w~ < d_r - 2 v~/w~ (Section III-A).

    Paper: Section III-A

    Also v~ <= v_bar and w~ <= omega_bar when those are given (the velocity box).

    Returns:
        One message per failing inequality; empty if all hold.
    """
    msgs: list[str] = []
    turn = v_tilde / omega_tilde  # turning radius at full speed, m
    if not turn < d_o:
        msgs.append(f"v~/omega~ = {turn:.4g} m must be < d_o = {d_o:.4g} m")
    if not d_o < d_t - 2.0 * turn:
        msgs.append(f"d_o = {d_o:.4g} m must be < d_t - 2 v~/omega~ = {d_t - 2.0 * turn:.4g} m")
    if not d_t < d_r:
        msgs.append(f"d_t - 2 v~/omega~ = {d_t - 2.0 * turn:.4g} m must be < "
                    f"d_r - 2 v~/omega~ = {d_r - 2.0 * turn:.4g} m (d_t < lidar range d_r)")
    if v_bar is not None and v_tilde > v_bar:
        msgs.append(f"v~ = {v_tilde:.4g} m/s must be <= v_bar = {v_bar:.4g} m/s")
    if omega_bar is not None and omega_tilde > omega_bar:
        msgs.append(f"omega~ = {omega_tilde:.4g} rad/s must be <= omega_bar = "
                    f"{omega_bar:.4g} rad/s")
    return msgs
