"""vision_transport.envs: the Gymnasium environment over the Simulation, and the
Simulation's pan-rate hook it drives."""

from __future__ import annotations

import ast
import importlib
import math
import sys
from pathlib import Path

import numpy as np
import pytest

import vision_transport
from vision_transport.config import load_scenario
from vision_transport.errors import ConfigError, VisionTransportError
from vision_transport.sim.simulation import Simulation

gymnasium = pytest.importorskip("gymnasium")

from gymnasium.error import ResetNeeded  # noqa: E402
from gymnasium.utils.env_checker import check_env  # noqa: E402

from vision_transport.envs import ENV_ID, PanTrackingEnv  # noqa: E402

SCENARIO = "paper-experiment"
SMALL = ["camera.width_px=320", "camera.height_px=240"]
SHORT = [*SMALL, "scenario.duration_s=2.0"]
TINY = [*SMALL, "scenario.duration_s=0.5"]

# check_env's advice on the spaces (inf observation bounds, an action range beyond
# [-1, 1]) is by design here.
quiet_spaces = pytest.mark.filterwarnings("ignore:.*Box (action|observation) space")


@quiet_spaces
def test_check_env_pan_rate():
    env = PanTrackingEnv(SCENARIO, SHORT)
    try:
        check_env(env.unwrapped, skip_render_check=True)
    finally:
        env.close()
    env.close()  # idempotent


@quiet_spaces
def test_check_env_gains_and_one_run_per_episode():
    env = PanTrackingEnv(SCENARIO, TINY, follower=2, action="gains", pan_effort_weight=0.1)
    try:
        check_env(env.unwrapped, skip_render_check=True)
        low, high = env.action_space.low, env.action_space.high
        assert low.tolist() == [0.0, 0.0] and high[1] == 1e3
        assert float(high[0]) < math.radians(env.scenario.camera.hfov_deg) / 2
        gains = np.array([0.3, 0.5], dtype=np.float32)
        results = []
        for _ in range(2):
            env.reset(seed=5)
            obs, reward, terminated, truncated, info = env.step(gains)
            results.append((obs, reward))
            sim = env._sim
            assert terminated and not truncated and info["steps"] == 11
            assert reward == pytest.approx(-info["tag_loss_rate"] - 0.1 * info["pan_effort_rad"])
            assert sim.scenario.camera.delta_c_rad == pytest.approx(0.3)
            with pytest.raises(ResetNeeded):
                env.step(gains)
        assert np.array_equal(results[0][0], results[1][0]) and results[0][1] == results[1][1]
        env.reset(seed=5)
        env.step(gains)
        assert env._sim is sim  # the same gains: the simulation is reused
        env.reset(seed=5)
        with pytest.raises(ConfigError, match="outside"):
            env.step(np.array([1.0, 0.5]))  # beyond half the field of view
    finally:
        env.close()


def test_same_seed_and_actions_give_the_same_trajectory():
    actions = [np.array([r], dtype=np.float32) for r in np.linspace(-1.0, 2.0, 10)]
    env = PanTrackingEnv(SCENARIO, SHORT)
    try:
        runs = []
        for _ in range(2):
            obs, _ = env.reset(seed=3)
            trace = [obs]
            sim = env._sim
            for a in actions:
                obs, reward, terminated, truncated, info = env.step(a)
                assert not (terminated or truncated)
                trace += [obs, reward, info["t_s"], info["true_relative"]]
            runs.append(trace)
        assert env._sim is sim  # one simulation across episodes
        for x, y in zip(*runs, strict=True):
            assert np.array_equal(x, y)
        drawn = []
        for _ in range(2):  # no seed: the simulation seed is drawn from np_random
            env.reset(seed=3)
            drawn.append(env.reset()[1]["seed"])
        assert drawn[0] == drawn[1] != 3
    finally:
        env.close()


def test_observation_is_measured_not_true():
    env = PanTrackingEnv(SCENARIO, SHORT, follower=1)
    names = PanTrackingEnv.observation_names
    ix, iy, idet = names.index("x_m"), names.index("y_m"), names.index("detected")
    try:
        obs, info = env.reset(seed=0)
        assert env.observation_space.shape == (len(names),)
        errors = []
        for _ in range(12):
            if obs[idet]:
                true = info["true_relative"]
                errors.append(abs(float(obs[ix]) - true[0]) + abs(float(obs[iy]) - true[1]))
            else:
                assert obs[ix] == 0.0 and obs[iy] == 0.0
            assert obs in env.observation_space
            obs, _, _, _, info = env.step(np.array([0.0], dtype=np.float32))
        assert len(errors) >= 4
        assert max(errors) < 0.2  # PnP is close ...
        assert max(errors) > 1e-4  # ... but not the truth
    finally:
        env.close()


def test_episode_ends_truncated_and_reward_counts_lost_frames():
    env = PanTrackingEnv(SCENARIO, TINY, pan_effort_weight=0.5)
    rate = env.scenario.camera.pan_rate_max_radps
    try:
        env.reset(seed=1)
        steps, done = 0, False
        while not done:
            # Full speed away from the leader: the tag is soon out of view.
            _, reward, terminated, truncated, info = env.step(np.array([rate]))
            steps += 1
            done = terminated or truncated
            lost = -1.0 if info["frame_due"] and not info["detected"] else 0.0
            effort = 0.0 if done else 0.5 * rate * env.dt_s
            assert reward == pytest.approx(lost - effort)
        assert truncated and not terminated and steps == 10
        assert 0.0 < info["tag_loss_rate"] <= 1.0
        with pytest.raises(ResetNeeded):
            env.step(np.array([0.0]))
        obs, _ = env.reset(seed=1)
        assert obs in env.observation_space
        with pytest.raises(ConfigError, match="finite"):
            env.step(np.array([math.nan]))
    finally:
        env.close()


def test_simulation_pan_rates_replace_the_camera_law():
    sc = load_scenario(SCENARIO, [*SMALL, "scenario.duration_s=1.5"])
    limit, pan_max = sc.camera.pan_rate_max_radps, sc.camera.pan_max_rad
    with Simulation(sc) as sim:
        records = [sim.step(pan_rates={1: 0.5}) for _ in range(4)]
        pans = [r.followers[0].pan_rad for r in records]
        assert [r.followers[0].pan_rate_radps for r in records] == [0.5] * 4
        assert np.allclose(np.diff(pans), 0.5 * sim.dt_s)
        records = [sim.step(pan_rates={1: 100.0}) for _ in range(20)]
        assert all(r.followers[0].pan_rate_radps == limit for r in records)
        pans = [r.followers[0].pan_rad for r in records]
        expected = [min(p + limit * sim.dt_s, pan_max) for p in pans[:-1]]
        assert np.allclose(pans[1:], expected) and pans[-1] == pan_max  # until the limit
        rec = sim.step(pan_rates={1: -100.0})
        assert rec.followers[0].pan_rate_radps == -limit
        with pytest.raises(VisionTransportError, match="no follower"):
            sim.step(pan_rates={7: 0.1})


def test_gymnasium_make_and_render():
    env = gymnasium.make(ENV_ID, scenario=SCENARIO, overrides=TINY, render_mode="rgb_array")
    try:
        assert isinstance(env.unwrapped, PanTrackingEnv)
        env.reset(seed=0)
        image = env.render()
        assert image.shape == (240, 320, 3) and image.dtype == np.uint8 and image.any()
        _, _, _, _, info = env.step(env.action_space.sample())
        assert "true_relative" in info
    finally:
        env.close()
    plain = PanTrackingEnv(SCENARIO, TINY)
    assert plain.render() is None
    importlib.reload(sys.modules["vision_transport.envs"])  # registering again is fine


def test_bad_arguments_name_the_argument():
    cases = [({"follower": 3}, "follower"), ({"follower": 0}, "follower"),
             ({"follower": True}, "follower"), ({"action": "torque"}, "action"),
             ({"overrides": "camera.k_c=1"}, "overrides"),
             ({"pan_effort_weight": -1.0}, "pan_effort_weight"),
             ({"render_mode": "human"}, "render_mode")]
    for kwargs, key in cases:
        with pytest.raises(ConfigError) as err:
            PanTrackingEnv(SCENARIO, **kwargs)
        assert err.value.key == key
    with pytest.raises(ConfigError, match="did you mean"):
        PanTrackingEnv(SCENARIO, ["camera.widht_px=320"])
    env = PanTrackingEnv(load_scenario(SCENARIO), SMALL)  # a resolved Scenario, overridden
    assert env.scenario.camera.width_px == 320


def test_missing_gymnasium_is_a_one_line_config_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "gymnasium", None)  # import gymnasium: ImportError
    for name in [n for n in sys.modules if n.startswith("vision_transport.envs")]:
        monkeypatch.delitem(sys.modules, name)  # restored after the test
    with pytest.raises(ConfigError) as err:
        importlib.import_module("vision_transport.envs")
    text = str(err.value)
    assert "\n" not in text and "'rl'" in text and "pip install vision-transport[rl]" in text


def test_nothing_else_in_the_package_imports_envs():
    root = Path(vision_transport.__file__).parent
    bad = []
    for path in root.rglob("*.py"):
        if path.relative_to(root).parts[0] == "envs":
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                     else [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
            bad += [f"{path}: {n}" for n in names if n.startswith("vision_transport.envs")]
    assert bad == []
