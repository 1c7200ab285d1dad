"""A Gymnasium environment: keep the leader's tag in one follower's pan camera.

:class:`PanTrackingEnv` wraps one :class:`~vision_transport.sim.simulation.Simulation`
(one PyBullet client, built on the first :meth:`~PanTrackingEnv.reset` and reused across
episodes). Every robot runs its own software as in ``vision-transport run``; the agent
takes the place of the chosen follower's camera-tracking law in one of two ways:

- ``action="pan_rate"``: one env step is one control period ``dt_s``; the action is that
  follower's pan rate omega_c, rad/s, shape (1,), in [-pan_rate_max, pan_rate_max]. The
  other followers keep their own camera law. Reward: -1 on a step where the follower's
  camera frame was due and the tag was not detected, minus
  ``pan_effort_weight * |omega_c| * dt_s``.
- ``action="gains"``: an episode is one whole closed-loop run: the action (delta_c_rad,
  k_c), shape (2,), sets the camera law's dead zone (rad, in [0, half the horizontal
  field of view)) and gain (1/s, ``camera.k_c``'s range) of every follower, and the one
  step runs the simulation to its end. Reward: minus the follower's tag-loss fraction of
  the run (frames without a detection / frames) minus ``pan_effort_weight`` times its pan
  effort, the integral of |omega_c| dt over the run, rad.

Timing (``"pan_rate"``): :meth:`~PanTrackingEnv.reset` senses t_0 = 0 (the motor idle,
0 rad/s, over the first period) and returns that observation. Each step then senses the
next control time t_{k+1}, returns that observation and sets the motor to the action over
[t_{k+1}, t_{k+2}] (a simulation step senses before it acts). An action chosen on the
observation of t_k thus turns the camera one control period later, and what it does to
the detection shows in the observation (and the -1 term of the reward) returned by the
next call to ``step``; the effort term is the action's own. The observation's
``pan_rate_radps`` is the rate just set, so the pending motion is part of what the agent
sees.

The observation is what the follower's software knows, never the truth; the truth is in
``info`` (see :meth:`PanTrackingEnv.step`).
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Sequence
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.error import ResetNeeded

from vision_transport.config import (
    CameraConfig,
    Scenario,
    apply_overrides,
    from_dict,
    load_scenario,
    to_dict,
)
from vision_transport.errors import ConfigError
from vision_transport.records import StepRecord
from vision_transport.sim.simulation import Simulation

#: The ``source`` of the ConfigErrors raised on bad constructor arguments or actions.
SOURCE = "PanTrackingEnv"

#: The values of the ``action`` argument.
ACTIONS = ("pan_rate", "gains")

#: ``since_detection_s`` stops growing here (and starts here: no detection yet), s.
SINCE_DETECTION_CAP_S = 10.0


def _field_range(cls: type, name: str) -> tuple[float, float]:
    """The (lo, hi) range the scenario loader accepts for field ``name`` of ``cls``."""
    meta = next(f.metadata for f in dataclasses.fields(cls) if f.name == name)
    return float(meta["lo"]), float(meta["hi"])


def _below(x: float) -> np.float32:
    """The largest float32 strictly below ``x``."""
    y = np.float32(x)
    while float(y) >= x:
        y = np.nextafter(y, np.float32(-np.inf))
    return y


def _resolve(scenario: Scenario | str | os.PathLike, overrides: Sequence[str]) -> Scenario:
    """The scenario of the constructor's ``scenario`` and ``overrides`` arguments."""
    if isinstance(overrides, str) or not all(isinstance(o, str) for o in overrides):
        raise ConfigError(SOURCE, "overrides",
                          f"expected a sequence of 'KEY=VALUE' strings, got {overrides!r}")
    items = list(overrides)
    if isinstance(scenario, Scenario):
        if not items:
            return scenario
        # The same checks as a file: the resolved scenario as data, overridden, rebuilt.
        keep = any(o.split("=", 1)[0].strip() == "scenario.duration_s" for o in items)
        return from_dict(apply_overrides(to_dict(scenario), items),
                         f"<Scenario {scenario.scenario.name}>", keep_duration=keep)
    if isinstance(scenario, str | os.PathLike):
        return load_scenario(os.fspath(scenario), items)
    raise ConfigError(SOURCE, "scenario", "expected a built-in name, a .toml path or a "
                      f"Scenario, got {type(scenario).__name__}")


class PanTrackingEnv(gymnasium.Env):
    """One follower's pan camera as a Gymnasium environment (module docstring).

    Args:
        scenario: a built-in scenario name (``"paper-sim"``), a .toml path, or a resolved
            :class:`~vision_transport.config.Scenario`.
        overrides: ``KEY=VALUE`` strings as ``run --set`` takes them, e.g.
            ``"camera.width_px=320"``, applied in order through the scenario loader.
        follower: the follower the agent drives, 1-based (``f1`` is 1).
        action: ``"pan_rate"`` (the agent sets omega_c every step) or ``"gains"`` (the
            agent sets delta_c and k_c once per run).
        pan_effort_weight: what a radian of pan travel costs in reward, >= 0 (1/rad).
        render_mode: None, or ``"rgb_array"``: :meth:`render` returns the follower's
            latest full camera image (the simulation then keeps a full image of every
            exposure, which costs a render per frame in window mode; results unchanged).

    Attributes:
        scenario: the resolved scenario (the gains mode runs it with the action's gains).
        follower: the driven follower's number. action: the action mode.
        action_space: ``"pan_rate"``: Box(-w, w, (1,), float32), w =
            ``camera.pan_rate_max_radps``, rad/s. ``"gains"``: Box([0, k_lo], [dc_hi,
            k_hi], (2,), float32) for (delta_c_rad, k_c): dc_hi the largest float32 below
            half of ``camera.hfov_deg`` in rad, [k_lo, k_hi] the range ``camera.k_c``
            accepts, 1/s.
        observation_space: Box float32 of shape (10,), the entries ``observation_names``:
            ``detected`` 1 if the tag was detected this step else 0; ``x_m``, ``y_m``,
            ``theta_rad`` the leader's pose measured from this step's frame in the
            follower body frame (m, m, rad; 0 when not detected); ``delta_rad`` the
            bearing the camera law used (measured, else predicted; rad, 0 if none) and
            ``has_delta`` 1 if there was one; ``pan_rad`` the pan angle, rad;
            ``pan_rate_radps`` the pan rate applied from this step on, rad/s;
            ``belief_sigma_m`` the belief's 1-sigma position uncertainty, m;
            ``since_detection_s`` time since the last detection, s, capped at 10
            (10 before the first). In the gains mode the observation of :meth:`reset`
            carries nothing (zeros, ``since_detection_s`` 10) and the step's is the
            run's last step.
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 20}

    #: The entries of the observation vector, in order (units in the class docstring).
    observation_names = ("detected", "x_m", "y_m", "theta_rad", "delta_rad", "has_delta",
                         "pan_rad", "pan_rate_radps", "belief_sigma_m", "since_detection_s")

    def __init__(self, scenario: Scenario | str | os.PathLike, overrides: Sequence[str] = (),
                 follower: int = 1, action: str = "pan_rate", pan_effort_weight: float = 0.01,
                 render_mode: str | None = None) -> None:
        sc = self.scenario = _resolve(scenario, overrides)
        n_f = len(sc.followers)
        if isinstance(follower, bool) or not isinstance(follower, int | np.integer) \
                or not 1 <= follower <= n_f:
            raise ConfigError(SOURCE, "follower", f"must be a follower number 1..{n_f} of "
                              f"scenario {sc.scenario.name!r}, got {follower!r}")
        if action not in ACTIONS:
            raise ConfigError(SOURCE, "action", f"{action!r} is not one of "
                              f"{', '.join(ACTIONS)}")
        try:
            weight = float(pan_effort_weight)
        except (TypeError, ValueError):
            weight = math.nan
        if not (math.isfinite(weight) and weight >= 0.0):
            raise ConfigError(SOURCE, "pan_effort_weight",
                              f"must be a finite number >= 0, got {pan_effort_weight!r}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ConfigError(SOURCE, "render_mode",
                              f"{render_mode!r} is not one of None, rgb_array")
        self.follower = int(follower)
        self.action = action
        self.pan_effort_weight = weight
        self.render_mode = render_mode
        self.dt_s = sc.scenario.dt_s
        self.metadata = {**type(self).metadata, "render_fps": 1.0 / self.dt_s}
        cam = sc.camera
        if action == "pan_rate":
            w = cam.pan_rate_max_radps
            self.action_space = spaces.Box(-w, w, shape=(1,), dtype=np.float32)
        else:
            k_lo, k_hi = _field_range(CameraConfig, "k_c")
            dc_hi = _below(math.radians(cam.hfov_deg) / 2.0)
            self.action_space = spaces.Box(np.array([0.0, k_lo], dtype=np.float32),
                                           np.array([dc_hi, k_hi], dtype=np.float32),
                                           dtype=np.float32)
        inf, pi = np.inf, math.pi
        low = [0.0, -inf, -inf, -pi, -pi, 0.0, -cam.pan_max_rad, -cam.pan_rate_max_radps,
               0.0, 0.0]
        high = [1.0, inf, inf, pi, pi, 1.0, cam.pan_max_rad, cam.pan_rate_max_radps, inf,
                SINCE_DETECTION_CAP_S]
        self.observation_space = spaces.Box(np.array(low, dtype=np.float32),
                                            np.array(high, dtype=np.float32),
                                            dtype=np.float32)
        self._sim: Simulation | None = None
        self._needs_reset = True
        self._start_episode(0)

    # -- the episode -----------------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode: the simulation back at t = 0 with simulation seed ``seed``.

        Args:
            seed: the simulation's seed (every noise source and ``[variation]``'s draw);
                None: drawn from ``self.np_random`` (seeded by the first ``reset(seed=)``,
                else at random). ``reset(seed=s)`` always gives the same episode for the
                same actions.
            options: unused.

        Returns:
            (observation (10,) float32, info): ``"pan_rate"``: the sensing at t = 0 and
            :meth:`step`'s info keys; ``"gains"``: a blank observation, info ``seed``.

        Raises:
            ConfigError: ``"pan_rate"`` and a scenario that ends at its first step.
        """
        super().reset(seed=seed)
        sim_seed = int(seed) if seed is not None else int(
            self.np_random.integers(0, 2**63 - 1))
        self._start_episode(sim_seed)
        if self.action == "gains":
            self._needs_reset = False
            return self._blank_observation(), {"seed": sim_seed}
        sim = self._simulation(self.scenario)
        sim.reset(sim_seed)
        rec = sim.step(pan_rates={self.follower: 0.0})
        if rec.done:
            raise ConfigError(SOURCE, "scenario.duration_s", "the run ends at its first step: "
                              f"no episode (needs >= 2 control periods of {self.dt_s} s)")
        self._account(rec)
        self._needs_reset = False
        return self._observe(rec), self._info(rec)

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Advance one control period (``"pan_rate"``) or the whole run (``"gains"``).

        Args:
            action: (1,) pan rate, rad/s (clipped to the motor's limit as the simulation
                applies it), or (2,) (delta_c_rad, k_c), which must lie in the action space.

        Returns:
            (observation (10,) float32, reward, terminated, truncated, info). ``"pan_rate"``:
            terminated when the run ended with the goal reached, truncated when it ended
            without (the duration ran out). ``"gains"``: terminated is always True (the
            run is the episode's one step), truncated False. ``info``: ``t_s`` (s),
            ``frame_due`` (a camera frame of the follower this step), ``detected``,
            ``goal_reached``, ``tag_loss_rate`` (lost / due frames so far, 0 before the
            first), ``frames`` (due so far), ``pan_effort_rad`` (sum of |omega_c| dt
            applied so far, rad: the rate set, charged even while the pan sits at its
            limit), ``true_relative`` (3,) the leader's true (x_m, y_m,
            theta_rad) in the follower's body frame (truth: never in the observation),
            ``seed``; ``"gains"`` adds ``delta_c_rad``, ``k_c`` and ``steps``.

        Raises:
            gymnasium.error.ResetNeeded: before :meth:`reset`, or after the episode ended.
            ConfigError: an action of the wrong size, not finite, or (gains) outside the
                action space.
        """
        if self._needs_reset:
            raise ResetNeeded("the episode is over (or never began): call reset() first")
        vec = self._action_vector(action)
        if self.action == "gains":
            return self._run_gains(float(vec[0]), float(vec[1]))
        rec = self._sim.step(pan_rates={self.follower: float(vec[0])})
        lost, effort = self._account(rec)
        reward = (-1.0 if lost else 0.0) - self.pan_effort_weight * effort
        if rec.done:
            self._needs_reset = True
        terminated = bool(rec.done and rec.goal_reached)
        truncated = bool(rec.done and not rec.goal_reached)
        return self._observe(rec), float(reward), terminated, truncated, self._info(rec)

    def render(self) -> np.ndarray | None:
        """The follower's latest full camera image, uint8 (H, W, 3) RGB, row 0 at the top
        (black before the first frame), with ``render_mode="rgb_array"``; else None."""
        if self.render_mode != "rgb_array":
            return None
        if self._last_rgb is None:
            cam = self.scenario.camera
            return np.zeros((cam.height_px, cam.width_px, 3), dtype=np.uint8)
        return np.array(self._last_rgb, dtype=np.uint8)

    def close(self) -> None:
        """Disconnect the simulation (idempotent; a later :meth:`reset` builds a new one)."""
        if self._sim is not None:
            self._sim.close()
            self._sim = None
        self._needs_reset = True
        super().close()

    # -- internals -------------------------------------------------------------------------

    def _start_episode(self, sim_seed: int) -> None:
        """Zero the episode's counters."""
        self._sim_seed = sim_seed
        self._frames = 0
        self._lost = 0
        self._effort_rad = 0.0
        self._last_detection_t: float | None = None
        self._last_rgb: np.ndarray | None = None

    def _simulation(self, sc: Scenario) -> Simulation:
        """The simulation of ``sc``: the one built before if it runs ``sc``, else a new
        one (the old one closed)."""
        if self._sim is not None and self._sim.scenario != sc:
            self._sim.close()
            self._sim = None
        if self._sim is None:
            every = 1 if self.render_mode == "rgb_array" else 0
            self._sim = Simulation(sc, full_frames_every=every)
        return self._sim

    def _run_gains(self, delta_c: float, k_c: float
                   ) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """The gains mode's one step: the whole run with (delta_c, k_c) for every follower."""
        sc = self.scenario
        sim = self._simulation(dataclasses.replace(
            sc, camera=dataclasses.replace(sc.camera, delta_c_rad=delta_c, k_c=k_c)))
        sim.reset(self._sim_seed)
        rec = sim.step()
        self._account(rec)
        while not rec.done:
            rec = sim.step()
            self._account(rec)
        self._needs_reset = True
        loss = self._lost / self._frames if self._frames else 0.0
        reward = 0.0 - loss - self.pan_effort_weight * self._effort_rad
        info = {**self._info(rec), "delta_c_rad": delta_c, "k_c": k_c, "steps": rec.index + 1}
        return self._observe(rec), float(reward), True, False, info

    def _action_vector(self, action: Any) -> np.ndarray:
        """``action`` as a float64 vector of the action space's size, checked."""
        shape = self.action_space.shape
        try:
            vec = np.asarray(action, dtype=float).reshape(shape)
        except (TypeError, ValueError):
            raise ConfigError(SOURCE, "action", f"expected an array of shape {shape}, got "
                              f"{action!r}") from None
        if not np.all(np.isfinite(vec)):
            raise ConfigError(SOURCE, "action", f"must be finite, got {vec.tolist()}")
        if self.action == "gains":
            low, high = self.action_space.low, self.action_space.high
            if np.any(vec < low) or np.any(vec > high):
                raise ConfigError(SOURCE, "action", f"(delta_c_rad, k_c) = {vec.tolist()} "
                                  f"outside [{low.tolist()}, {high.tolist()}]")
        return vec

    def _account(self, rec: StepRecord) -> tuple[bool, float]:
        """Count the step into the episode's frames, losses, effort, last detection and
        image. Returns (a due frame lost the tag, the pan travel charged for it, rad)."""
        fs = rec.followers[self.follower - 1]
        # Ideal sensing renders no frame: a due step is one with a measurement.
        due = fs.frame is not None or fs.measurement is not None
        lost = due and fs.measurement is None
        self._frames += due
        self._lost += lost
        if fs.measurement is not None:
            self._last_detection_t = rec.t_s
        if fs.display_frame is not None and fs.display_frame.rgb.size:
            self._last_rgb = fs.display_frame.rgb
        # The last step's rate is never applied (the run is over).
        effort = 0.0 if rec.done else abs(fs.pan_rate_radps) * self.dt_s
        self._effort_rad += effort
        return lost, effort

    def _observe(self, rec: StepRecord) -> np.ndarray:
        """The observation of step ``rec`` (after :meth:`_account`), (10,) float32."""
        fs = rec.followers[self.follower - 1]
        m = fs.measurement
        since = (SINCE_DETECTION_CAP_S if self._last_detection_t is None
                 else min(SINCE_DETECTION_CAP_S, rec.t_s - self._last_detection_t))
        obs = np.array([
            0.0 if m is None else 1.0,
            0.0 if m is None else m.x_m,
            0.0 if m is None else m.y_m,
            0.0 if m is None else m.theta_rad,
            0.0 if fs.delta_rad is None else fs.delta_rad,
            0.0 if fs.delta_rad is None else 1.0,
            fs.pan_rad,
            fs.pan_rate_radps,
            fs.belief_sigma_m,
            since,
        ], dtype=np.float32)
        space = self.observation_space
        return np.clip(obs, space.low, space.high)

    def _blank_observation(self) -> np.ndarray:
        """Nothing observed yet: zeros, ``since_detection_s`` at its cap."""
        obs = np.zeros(self.observation_space.shape, dtype=np.float32)
        obs[-1] = SINCE_DETECTION_CAP_S
        return obs

    def _info(self, rec: StepRecord) -> dict[str, Any]:
        """The info dict of step ``rec`` (a fresh one: nothing shared between calls)."""
        fs = rec.followers[self.follower - 1]
        return {
            "t_s": float(rec.t_s),
            "frame_due": bool(fs.frame is not None or fs.measurement is not None),
            "detected": fs.measurement is not None,
            "goal_reached": bool(rec.goal_reached),
            "tag_loss_rate": self._lost / self._frames if self._frames else 0.0,
            "frames": int(self._frames),
            "pan_effort_rad": float(self._effort_rad),
            "true_relative": np.array(rec.truth.relative[self.follower - 1], dtype=float),
            "seed": int(self._sim_seed),
        }
