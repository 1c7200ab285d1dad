"""``[controller] kind``: the key, its choices, and what the follower agent runs."""

from __future__ import annotations

import numpy as np
import pytest

from vision_transport.config import CONTROLLER_KINDS, ControllerConfig, dump_toml, load_scenario
from vision_transport.config.control_params import follower_controller, follower_params
from vision_transport.control.baselines.distributed import (
    cbf_qp_step,
    hqp_step,
    make_baseline_params,
)
from vision_transport.control.preservation import FollowerObservation, follower_step
from vision_transport.errors import ConfigError


def test_default_and_choices():
    assert load_scenario("paper-sim").controller == ControllerConfig(kind="paper")
    assert CONTROLLER_KINDS == ("paper", "cbf-qp", "hqp")
    for kind in CONTROLLER_KINDS:
        assert load_scenario("paper-experiment", [f"controller.kind={kind}"]).controller.kind \
            == kind


def test_a_bad_kind_names_the_key():
    with pytest.raises(ConfigError) as err:
        load_scenario("paper-sim", ["controller.kind=mpc"])
    assert "controller.kind" in str(err.value)


def test_the_resolved_scenario_writes_the_table():
    assert '[controller]\nkind = "hqp"' in dump_toml(
        load_scenario("paper-sim", ["controller.kind=hqp"]))


def test_the_agent_runs_the_controller_the_key_names():
    rng = np.random.default_rng(3)
    nb = np.array([[1.0, 1.0], [0.0, 2.0], [-1.0, 1.0]]) + rng.normal(0, 0.2, (3, 2))
    obs = FollowerObservation(0.1, -0.1, 0.05, 0.5, 0.1, nb, rng.uniform(-4, 4, (30, 2)))
    for kind, want in (("paper", None), ("cbf-qp", cbf_qp_step), ("hqp", hqp_step)):
        sc = load_scenario("paper-sim", [f"controller.kind={kind}"])
        params = follower_params(sc, 1)
        got = follower_controller(sc, params)(obs)
        if want is None:
            ref = follower_step(obs, params)
        else:
            ref = want(obs, make_baseline_params(params, sc.scenario.dt_s)).command
        assert (got.v, got.omega, got.process) == (ref.v, ref.omega, ref.process)
