"""The follower's belief of the leader's relative pose, through tag loss.

State: the leader pose ``m = (x, y, theta)`` in the follower body frame. Between updates
the follower moves with its odometry (v_f, omega_f) and the leader with its broadcast
velocities (v_l, omega_l). Over a step dt with both held constant the exact new relative
pose is the SE(2) composition

    m(t + dt) = D_f(dt)^-1 * m(t) * D_l(dt),

where ``D(dt)`` is the exact unicycle increment of a robot in its own frame (an arc of
radius v/omega, or a straight segment when omega = 0). It integrates the relative
kinematics ``x' = v_l cos(theta) - v_f + omega_f y``, ``y' = v_l sin(theta) - omega_f x``,
``theta' = omega_l - omega_f`` without discretisation error for piecewise-constant
velocities (zero-order hold, as the controller applies them).

A measurement that reaches the estimator late (``camera.latency_s``: stamped with its
exposure time, delivered later) is first carried from its exposure to now through the
same compositions, with the velocities held over each interval since (a short history of
them is kept); a measurement of the present is fused as it is.

A measurement is fused with a fixed-gain complementary filter on the prediction:
``m = m_pred + g * (z - m_pred)`` (heading innovation wrapped) with ``g = (gain_xy,
gain_xy, gain_theta)``. Defaults ``gain_xy = 1.0`` (take the measured position: PnP
position error is ~1 % of range, better than odometry drift) and ``gain_theta = 0.5``
(single-frame tag heading is the noisy part of PnP at range, a few degrees; the prediction
from broadcast velocities is good over one frame, so averaging halves the variance at one
frame of lag). A measurement whose heading innovation exceeds ``gate_theta_rad`` while the
estimate is fresh is taken as the flipped IPPE branch and its heading is not fused (at
most ``gate_max_run`` times in a row).

Uncertainty: a covariance ``P`` (3x3, m^2 and rad^2) rides along. A fused measurement
sets it to the fixed-gain update ``(I - G) P (I - G)^T + G R G^T`` with the PnP noise
``R = diag((r_rel rho)^2, (r_rel rho)^2, r_theta^2)`` at range rho; between measurements
it is propagated through the Jacobian of the composition above (the heading's
uncertainty turns into position uncertainty as the leader drives) plus a random walk
``diag(q_xy^2, q_xy^2, q_theta^2) dt`` for what the broadcast velocities and odometry do
not say (latency, lost broadcasts, wheel slip). :attr:`LeaderEstimator.position_sigma_m`
is the 1-sigma radius of the position part; the follower stops trusting its belief when
it grows past ``[estimator] trust_sigma_m``. Before the first measurement the prior's
covariance is ``prior_sigma_m`` in position.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vision_transport.control.geometry import compose, inverse, unicycle_integrate, wrap_angle
from vision_transport.records import RelativePose

#: How far back the velocity history for late measurements reaches, s.
HISTORY_S = 2.5


def unicycle_increment(v_mps: float, omega_radps: float, dt_s: float) -> np.ndarray:
    """Exact displacement ``(dx, dy, dtheta)`` of a unicycle in its own start frame, (3,).

    Eq. (1) integrated from the origin (:func:`~vision_transport.control.geometry.
    unicycle_integrate`); dt_s may be 0.
    """
    return np.array(unicycle_integrate(0.0, 0.0, 0.0, v_mps, omega_radps, dt_s))


@dataclass(frozen=True)
class MotionNoise:
    """The configured odometry error model of a differential drive (``[plant]``: slip and
    the calibration spreads), as a robot's software knows it, never the drawn errors.

    Per odometry increment of distance d (m) and turn a (rad), with D and A the distance
    and turn since the last correction (a fused measurement or fix), the variances of the
    increment's true distance and turn against the measured ones are

    - distance: ``alpha3 d + alpha4 a`` (slip, a random walk per metre and radian) plus
      the mean-radius bias ``(radius_spread^2 / 2) ((D + d)^2 - D^2)``;
    - turn: ``alpha1 a + alpha2 d`` plus the track bias ``track_spread^2 ((A + a)^2 -
      A^2)`` and the radius-difference bias ``(2 radius_spread^2 / b^2) ((D + d)^2 -
      D^2)``.

    The calibration errors are biases, fixed for the run: their error grows with the
    distance since the last correction (linearly in sigma), not with its square root,
    so they enter through the accumulated D and A (Borenstein & Feng's E_d and E_b: the
    wheels' radii each off by ``radius_spread``, so their mean by ``radius_spread /
    sqrt 2`` and their difference by ``radius_spread sqrt 2``).

    Attributes:
        alpha1: rad^2/rad. alpha2: rad^2/m. alpha3: m^2/m. alpha4: m^2/rad.
        radius_spread, track_spread: relative 1-sigma of each wheel radius and the track.
        track_m: nominal track b, m.
    """

    alpha1: float = 0.0
    alpha2: float = 0.0
    alpha3: float = 0.0
    alpha4: float = 0.0
    radius_spread: float = 0.0
    track_spread: float = 0.0
    track_m: float = 1.0

    def increment_variance(self, d_m: float, a_rad: float, since_m: float = 0.0,
                           since_rad: float = 0.0) -> tuple[float, float]:
        """(distance variance m^2, turn variance rad^2) of one increment of ``d_m`` (>= 0)
        and ``a_rad`` (>= 0) after ``since_m`` and ``since_rad`` since the last
        correction."""
        grow_d = (since_m + d_m) ** 2 - since_m ** 2
        grow_a = (since_rad + a_rad) ** 2 - since_rad ** 2
        rs2 = self.radius_spread ** 2
        var_d = self.alpha3 * d_m + self.alpha4 * a_rad + 0.5 * rs2 * grow_d
        var_a = (self.alpha1 * a_rad + self.alpha2 * d_m + self.track_spread ** 2 * grow_a
                 + 2.0 * rs2 * grow_d / self.track_m ** 2)
        return var_d, var_a


@dataclass(frozen=True)
class EstimatorNoise:
    """The noise model of :class:`LeaderEstimator`'s covariance.

    Attributes:
        meas_rel: PnP position error per metre of range, 1-sigma (-).
        meas_theta_rad: PnP heading error, 1-sigma, rad.
        walk_xy: position random walk, m/sqrt(s).
        walk_theta: heading random walk, rad/sqrt(s).
        prior_sigma_m, prior_sigma_rad: the prior's 1-sigma (the formation slot at start).
        motion: the odometry error model of both robots' drives (a drive plant), which
            the prediction adds for the leader's broadcast and the follower's own
            motion; None: none (the ideal plant, whose odometry is exact).
    """

    meas_rel: float = 0.02
    meas_theta_rad: float = 0.08
    walk_xy: float = 0.05
    walk_theta: float = 0.03
    prior_sigma_m: float = 0.1
    prior_sigma_rad: float = 0.1
    motion: MotionNoise | None = None


def _compose_jacobians(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """d(a (+) b)/da and d(a (+) b)/db for SE(2) poses (x, y, theta), each (3, 3)."""
    c, s = math.cos(float(a[2])), math.sin(float(a[2]))
    bx, by = float(b[0]), float(b[1])
    ja = np.array([[1.0, 0.0, -s * bx - c * by], [0.0, 1.0, c * bx - s * by], [0.0, 0.0, 1.0]])
    jb = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return ja, jb


class LeaderEstimator:
    """Belief of the leader's pose in one follower's body frame.

    Call :meth:`update` once per control step, with the step's measurement or None.

    Args:
        initial_pose: prior ``(x, y, theta)`` in the body frame, or None (no belief
            until the first measurement; :meth:`pose` returns None until then).
        gain_xy, gain_theta: filter gains in [0, 1] (1 = take the measurement).
        gate_theta_rad: heading innovation beyond which a measurement's heading is not
            fused (the other IPPE branch); applied only while the last fused measurement
            is younger than ``gate_max_age_s``.
        gate_max_age_s: see ``gate_theta_rad``, s.
        gate_max_run: after this many gated headings in a row the next one is fused.
        noise: the noise model of the covariance (:class:`EstimatorNoise`; defaults).
    """

    def __init__(self, initial_pose: np.ndarray | None = None, gain_xy: float = 1.0,
                 gain_theta: float = 0.5, gate_theta_rad: float = math.radians(25.0),
                 gate_max_age_s: float = 1.0, gate_max_run: int = 5,
                 noise: EstimatorNoise | None = None) -> None:
        if not (0.0 <= gain_xy <= 1.0 and 0.0 <= gain_theta <= 1.0):
            raise ValueError("estimator gains must be in [0, 1]")
        self.gain_xy = float(gain_xy)
        self.gain_theta = float(gain_theta)
        self.gate_theta_rad = float(gate_theta_rad)
        self.gate_max_age_s = float(gate_max_age_s)
        self._m: np.ndarray | None = (None if initial_pose is None
                                      else np.asarray(initial_pose, dtype=float).copy())
        self._t: float | None = None
        self._t_meas: float | None = None
        self._n_meas = 0
        self._n_lost_updates = 0
        self._n_gated = 0
        self.gate_max_run = int(gate_max_run)
        self._v = (0.0, 0.0, 0.0, 0.0)  # (v_l, omega_l, v_f, omega_f) held since last update
        # (start time, velocities) of the intervals of the last HISTORY_S, oldest first,
        # for late measurements (:meth:`carried`).
        self._history: list[tuple[float, tuple[float, float, float, float]]] = []
        self.noise = noise if noise is not None else EstimatorNoise()
        # Distance and turn of the leader and of this follower since the last fused
        # measurement (m, rad, m, rad): the calibration biases grow with them.
        self._driven = [0.0, 0.0, 0.0, 0.0]
        sp = self.noise.prior_sigma_m
        self._P = np.diag([sp * sp, sp * sp, self.noise.prior_sigma_rad ** 2])

    # -- queries -----------------------------------------------------------------------

    def pose(self) -> np.ndarray | None:
        """Believed leader pose ``[x, y, theta]`` in the body frame, shape (3,), or None."""
        return None if self._m is None else self._m.copy()

    @property
    def lost_for_s(self) -> float:
        """Time since the last fused measurement, s (inf if never measured)."""
        if self._t_meas is None or self._t is None:
            return math.inf
        return self._t - self._t_meas

    @property
    def covariance(self) -> np.ndarray:
        """Covariance of the belief (x, y, theta), (3, 3), m^2 / m rad / rad^2."""
        return self._P.copy()

    @property
    def position_sigma_m(self) -> float:
        """1-sigma radius of the believed position: sqrt of the largest eigenvalue of the
        position block of :attr:`covariance`, m."""
        # the larger eigenvalue of the symmetric 2x2 block in closed form (a LAPACK
        # call costs about 30 us here, and this is read several times a step)
        a, b, c = float(self._P[0, 0]), float(self._P[0, 1]), float(self._P[1, 1])
        top = 0.5 * (a + c) + math.hypot(0.5 * (a - c), b)
        return math.sqrt(max(top, 0.0))

    @property
    def heading_sigma_rad(self) -> float:
        """1-sigma of the believed heading, rad."""
        return math.sqrt(max(float(self._P[2, 2]), 0.0))

    @property
    def measured(self) -> bool:
        """True once a measurement has been fused."""
        return self._n_meas > 0

    @property
    def lost_updates(self) -> int:
        """Number of :meth:`update` calls without a measurement."""
        return self._n_lost_updates

    def bearing_in_camera(self, pan_rad: float, mount_x_m: float,
                          target_x_m: float = 0.0) -> float | None:
        """Bearing delta of the believed leader in the camera frame, rad, left positive.

        Args:
            pan_rad: current pan angle psi, rad.
            mount_x_m: pan axis ahead of the body centre, m.
            target_x_m: point of the leader to aim at, along the leader's x, m (0: its
                centre; ``-panel_offset`` aims at the back tag, like a detection's
                ``delta_rad``).

        Returns:
            ``wrap(atan2(y_p, x_p - mount_x) - psi)`` for the leader point p, or None with
            no belief.
        """
        if self._m is None:
            return None
        x, y, th = self._m
        px = x + target_x_m * math.cos(th)
        py = y + target_x_m * math.sin(th)
        return wrap_angle(math.atan2(py, px - mount_x_m) - pan_rad)

    def predicted(self, t_s: float) -> np.ndarray | None:
        """The belief propagated to ``t_s`` with the velocities held since the last
        update, without changing it, shape (3,), or None with no belief."""
        if self._m is None:
            return None
        if self._t is None or t_s <= self._t:
            return self._m.copy()
        dt = float(t_s) - self._t
        v_l, w_l, v_f, w_f = self._v
        return compose(compose(inverse(unicycle_increment(v_f, w_f, dt)), self._m),
                       unicycle_increment(v_l, w_l, dt))

    def carried(self, z, t_from_s: float, t_to_s: float) -> np.ndarray:
        """A relative pose ``z`` (3,) of time ``t_from_s`` carried to ``t_to_s`` (both
        within the history, ``t_from_s <= t_to_s`` = the last update's time) through the
        exact compositions with the velocities held over each interval between, (3,)."""
        m = np.asarray(z, dtype=float).copy()
        spans = self._history
        for k, (t0, vel) in enumerate(spans):
            t1 = spans[k + 1][0] if k + 1 < len(spans) else t_to_s
            a, b = max(t0, t_from_s), min(t1, t_to_s)
            if b - a <= 1e-12:
                continue
            v_l, w_l, v_f, w_f = vel
            m = compose(compose(inverse(unicycle_increment(v_f, w_f, b - a)), m),
                        unicycle_increment(v_l, w_l, b - a))
        return m

    def _remember(self, t_s: float) -> None:
        """Record the velocities held from ``t_s`` on (replacing an entry of ``t_s``)."""
        if self._history and self._history[-1][0] >= t_s - 1e-12:
            self._history[-1] = (t_s, self._v)
        else:
            self._history.append((t_s, self._v))
        while len(self._history) > 1 and self._history[1][0] < t_s - HISTORY_S:
            self._history.pop(0)

    # -- updates -----------------------------------------------------------------------

    def inflate_position(self, variance_m2: float) -> None:
        """Add ``variance_m2`` (m^2, >= 0) to both position variances of the belief: what
        the follower no longer knows about the leader's motion (a broadcast unheard for
        longer than the keep-alive, see ``estimator.stale_speed_sigma_mps``)."""
        if self._m is not None and variance_m2 > 0.0:
            self._P[0, 0] += variance_m2
            self._P[1, 1] += variance_m2

    def predict_to(self, t_s: float) -> None:
        """Propagate the belief to ``t_s`` with the velocities held since the last update."""
        if self._t is None:
            self._t = float(t_s)
            return
        dt = float(t_s) - self._t
        if dt < 0.0:
            raise ValueError(f"time went backwards: {t_s} < {self._t}")
        if self._m is not None and dt > 0.0:
            v_l, w_l, v_f, w_f = self._v
            d_l = unicycle_increment(v_l, w_l, dt)
            d_f = unicycle_increment(v_f, w_f, dt)
            a = inverse(d_f)
            inner = compose(self._m, d_l)
            j_inner, _ = _compose_jacobians(self._m, d_l)
            _, j_outer = _compose_jacobians(a, inner)
            j = j_outer @ j_inner
            n = self.noise
            self._P = j @ self._P @ j.T + np.diag(
                [n.walk_xy ** 2 * dt, n.walk_xy ** 2 * dt, n.walk_theta ** 2 * dt])
            self._m = compose(a, inner)
            if n.motion is not None:
                self._P += self._motion_covariance(n.motion, v_l, w_l, v_f, w_f, dt)
        self._t = float(t_s)

    def _motion_covariance(self, motion: MotionNoise, v_l: float, w_l: float, v_f: float,
                           w_f: float, dt: float) -> np.ndarray:
        """What the two robots' odometry errors over ``dt`` add to the covariance of the
        new relative pose ``m' = D_f^-1 m D_l`` (3, 3); the distances and turns since the
        last measurement advance by the step's.

        Each increment's error is taken along its own direction of travel (distance)
        and in its turn, both in the robot's own frame (right perturbation): the
        leader's ``D_l (+) delta`` moves ``m'`` by ``R(theta') delta``; the follower's
        ``D_f (+) delta`` gives ``m' = delta^-1 m'``, moved by ``[[-1, 0, y'], [0, -1,
        -x'], [0, 0, -1]] delta`` to first order.
        """
        x, y, th = (float(q) for q in self._m)
        c, s = math.cos(th), math.sin(th)
        d_l, a_l, d_f, a_f = abs(v_l) * dt, abs(w_l) * dt, abs(v_f) * dt, abs(w_f) * dt
        var_dl, var_al = motion.increment_variance(d_l, a_l, *self._driven[:2])
        var_df, var_af = motion.increment_variance(d_f, a_f, *self._driven[2:])
        self._driven = [self._driven[0] + d_l, self._driven[1] + a_l,
                        self._driven[2] + d_f, self._driven[3] + a_f]
        j_l = np.array([[c, 0.0], [s, 0.0], [0.0, 1.0]])
        j_f = np.array([[-1.0, y], [0.0, -x], [0.0, -1.0]])
        return (j_l @ np.diag([var_dl, var_al]) @ j_l.T
                + j_f @ np.diag([var_df, var_af]) @ j_f.T)

    def update(self, measurement: RelativePose | None, t_s: float, leader_v: float,
               leader_omega: float, own_v: float, own_omega: float, late: bool = False
               ) -> np.ndarray | None:
        """One estimator step.

        Propagates the belief to ``t_s`` with the velocities given at the previous call
        (they were applied over the elapsed interval), fuses ``measurement`` if given, and
        stores the velocities given now for the next interval.

        Args:
            measurement: this step's PnP result, or None (tag lost / no new frame).
            t_s: current time, s (non-decreasing).
            leader_v, leader_omega: leader's broadcast velocities, m/s and rad/s, to be
                applied from ``t_s`` on.
            own_v, own_omega: the follower's own velocities (odometry / command) from
                ``t_s`` on.
            late: the measurement may be older than ``t_s`` (camera latency): one of an
                earlier exposure (``measurement.t_s``) is carried to ``t_s`` first
                (:meth:`carried`), its noise grown by the random walk over its age, and
                the time since the last measurement counts from its exposure. False:
                taken as of ``t_s``.

        Returns:
            The belief after the step, shape (3,), or None if there is none yet.
        """
        self.predict_to(t_s)
        if measurement is not None:
            z = measurement.as_array()
            age = 0.0
            if late and measurement.t_s < t_s - 1e-9:
                z = self.carried(z, measurement.t_s, float(t_s))
                age = float(t_s) - measurement.t_s
            self._fuse(z, float(t_s), age)
        else:
            self._n_lost_updates += 1
        self._v = (float(leader_v), float(leader_omega), float(own_v), float(own_omega))
        self._remember(float(t_s))
        return self.pose()

    def hold_velocities(self, leader_v: float, leader_omega: float, own_v: float,
                        own_omega: float) -> None:
        """Replace the velocities held from the last :meth:`update` on.

        A controller learns its own command only after it used the fused belief, so it
        calls :meth:`update` with the previous command and then re-arms the prediction
        with the command it actually applies over the coming interval.
        """
        self._v = (float(leader_v), float(leader_omega), float(own_v), float(own_omega))
        if self._t is not None:
            self._remember(self._t)

    def hold_own_velocities(self, own_v: float, own_omega: float) -> None:
        """Replace only the follower's own velocities held for the coming interval (its
        odometry, where it differs from the command)."""
        v_l, w_l, _, _ = self._v
        self._v = (v_l, w_l, float(own_v), float(own_omega))
        if self._t is not None:
            self._remember(self._t)

    def _fuse(self, z: np.ndarray, t_s: float, age_s: float = 0.0) -> None:
        """Fuse ``z`` of time ``t_s - age_s``, carried to ``t_s``: its noise grows by the
        random walk over the carried ``age_s``, and the time since the last measurement
        counts from its exposure."""
        n = self.noise
        sxy = n.meas_rel * math.hypot(float(z[0]), float(z[1]))
        r = np.diag([sxy * sxy, sxy * sxy, n.meas_theta_rad ** 2])
        if age_s > 0.0:
            r = r + np.diag([n.walk_xy ** 2 * age_s, n.walk_xy ** 2 * age_s,
                             n.walk_theta ** 2 * age_s])
        if self._m is None or not self.measured:
            # first measurement (a prior is only a prior): take it whole
            self._m = z.copy()
            self._P = r
        else:
            innov = z - self._m
            innov[2] = wrap_angle(float(innov[2]))
            fresh = self.lost_for_s <= self.gate_max_age_s
            g_th = self.gain_theta
            if fresh and abs(innov[2]) > self.gate_theta_rad and self._n_gated < self.gate_max_run:
                # likely the other IPPE branch; after gate_max_run in a row the belief,
                # not the measurement, is the suspect, so the heading is fused again
                g_th = 0.0
                self._n_gated += 1
            else:
                self._n_gated = 0
            gains = np.array([self.gain_xy, self.gain_xy, g_th])
            self._m = self._m + gains * innov
            self._m[2] = wrap_angle(float(self._m[2]))
            keep = np.diag(1.0 - gains)
            self._P = keep @ self._P @ keep.T + np.diag(gains) @ r @ np.diag(gains)
        self._t_meas = t_s - age_s
        self._n_meas += 1
        self._driven = [0.0, 0.0, 0.0, 0.0]
