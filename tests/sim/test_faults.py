"""Faults (``[faults]``): each one seen in the logs of what it acts on, seeded, and a run
without faults untouched by the faults code."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vision_transport.config import load_scenario
from vision_transport.config.presets import data_overrides, preset_overrides
from vision_transport.errors import ConfigError
from vision_transport.eval.rundir.read import read_csv_columns
from vision_transport.records import LaserScan
from vision_transport.sim.faults import FaultInjector, draw_intervals
from vision_transport.sim.network import GilbertElliott, Network
from vision_transport.sim.simulation import Simulation
from vision_transport.studies.run import run_scenario

SMALL = ["plant.model=ideal", "camera.width_px=320", "camera.height_px=240",
         "scenario.duration_s=3.0"]


def _scenario(*extra: str, spec: str = "paper-experiment"):
    return load_scenario(spec, [*SMALL, *extra])


def _intervals(*items: dict) -> str:
    return data_overrides({"faults": {"intervals": list(items)}})[0]


def _steps(sc) -> list:
    with Simulation(sc) as sim:
        out = []
        while not sim.done:
            out.append(sim.step())
    return out


def _scan(n: int = 360, r: float = 2.0) -> LaserScan:
    ranges = np.full(n, r)
    ranges[::7] = math.inf
    return LaserScan(0.0, -math.pi, math.pi, 2 * math.pi / n, 0.1, 8.0, ranges)


# -- pure parts -------------------------------------------------------------------------


def test_draw_intervals_are_ordered_disjoint_and_near_their_means():
    rng = np.random.default_rng(3)
    iv = draw_intervals(rng, 8.0, 2.0, 20000.0)
    starts, ends = np.array(iv).T
    assert np.all(ends > starts) and np.all(starts[1:] >= ends[:-1])
    assert np.mean(ends - starts) == pytest.approx(2.0, rel=0.05)
    assert np.all((ends - starts >= 1.0) & (ends - starts <= 3.0))
    assert np.mean(starts[1:] - ends[:-1]) == pytest.approx(8.0, rel=0.1)
    assert draw_intervals(rng, 0.0, 2.0, 100.0) == []


def test_gilbert_elliott_has_its_loss_rate_and_burst_length():
    ch = GilbertElliott(0.2, 5.0, np.random.default_rng(0))
    lost = np.array([ch.lost(("leader", "f1")) for _ in range(200000)])
    assert lost.mean() == pytest.approx(0.2, abs=0.01)
    # Mean length of the runs of consecutive losses.
    edges = np.flatnonzero(np.diff(np.r_[0, lost.astype(int), 0]))
    bursts = edges[1::2] - edges[::2]
    assert bursts.mean() == pytest.approx(5.0, rel=0.05)
    with pytest.raises(ValueError):
        GilbertElliott(0.9, 1.0, np.random.default_rng(0))


def test_network_jitter_delays_within_its_range_and_reorders():
    net = Network(0.1, 0.0, np.random.default_rng(0), jitter_s=0.05,
                  jitter_rng=np.random.default_rng(1))
    for k in range(200):
        net.send(0.001 * k, ["f1"], k, sender="leader")
    assert net.deliver(0.0999) == {}
    got = net.deliver(0.2 + 0.1 + 0.05)["f1"]
    assert sorted(got) == list(range(200)) and got != sorted(got)


def test_lidar_dropouts_spurious_returns_and_outages():
    sc = _scenario("faults.lidar_dropout_rate=0.2", "faults.lidar_spurious_rate=0.1",
                   _intervals({"kind": "lidar_outage", "robot": "f1", "start_s": 1.0,
                               "end_s": 2.0}))
    inj = FaultInjector(sc, np.random.SeedSequence(0), ("leader", "f1", "f2"))
    scan = _scan()
    out, counts = inj.scans(0.0, [scan, scan, scan])
    for s in out:
        hit = np.isfinite(scan.ranges)
        dropped = hit & np.isinf(s.ranges)
        assert 0.1 < dropped.sum() / hit.sum() < 0.3
        # Spurious returns are short: below the true range (below range_max where
        # nothing was hit).
        assert np.all(s.ranges[hit & np.isfinite(s.ranges)] <= 2.0 + 1e-12)
        assert np.all(s.ranges[np.isfinite(s.ranges)] <= scan.range_max)
        assert np.all(s.ranges[np.isfinite(s.ranges)] >= scan.range_min)
        assert (s.ranges[hit & np.isfinite(s.ranges)] < 2.0).sum() > 5
    assert {f for f, _, _ in counts} == {"lidar_dropout", "lidar_spurious"}
    first_f1 = out[1]
    later, _ = inj.scans(1.5, [_scan(r=3.0)] * 3)
    assert later[1] is first_f1                 # outage: the driver's last scan again
    assert np.nanmax(np.where(np.isfinite(later[0].ranges), later[0].ranges, np.nan)) > 2.0
    after, _ = inj.scans(2.0, [_scan(r=3.0)] * 3)
    assert after[1] is not first_f1


def test_a_stalled_and_a_drifting_robot():
    sc = _scenario(_intervals({"kind": "motor_stop", "robot": "f1", "start_s": 1.0,
                               "end_s": 2.0},
                              {"kind": "odometry_drift", "robot": "f2", "start_s": 0.0,
                               "end_s": 1.0, "right_radius_error": 0.1},
                              {"kind": "odometry_drift", "robot": "f2", "start_s": 0.5,
                               "end_s": 3.0, "track_error": -0.2}))
    inj = FaultInjector(sc, np.random.SeedSequence(0), ("leader", "f1", "f2"))
    assert not inj.stalled("f1", 0.5) and inj.stalled("f1", 1.5) and not inj.stalled("f1", 2.0)
    assert inj.geometry_scale("f1", 1.5) is None
    assert inj.geometry_scale("f2", 0.2) == (1.0, 1.1, 1.0)
    assert inj.geometry_scale("f2", 0.7) == pytest.approx((1.0, 1.1, 0.8))   # overlapping
    assert inj.geometry_scale("f2", 2.0) == pytest.approx((1.0, 1.0, 0.8))


def test_bad_fault_input_is_a_config_error():
    for extra in (_intervals({"kind": "odometry_drift", "robot": "f7", "start_s": 0.0,
                              "end_s": 1.0}),
                  "faults.odometry_robot=f1", "faults.comms_loss_rate=0.9",
                  _intervals({"kind": "occlusion", "robot": "leader", "start_s": 0.0,
                              "end_s": 1.0}),
                  _intervals({"kind": "occlusion", "robot": "f1", "start_s": 2.0,
                              "end_s": 1.0}),
                  _intervals({"kind": "motor_stop", "robot": "f1", "start_s": 0.0,
                              "end_s": 1.0, "track_error": 0.1}),
                  "faults.occlusion_period_s=1.0", "faults.camera_drop_rate=1.5"):
        with pytest.raises(ConfigError):
            _scenario(extra)


def test_harsh_preset_sets_what_it_says():
    sc = load_scenario("paper-sim", preset_overrides("harsh"))
    fa = sc.faults
    assert (sc.lidar.noise_std_m, sc.comms.latency_s) == (0.02, 0.1)
    assert (fa.lidar_dropout_rate, fa.comms_loss_rate, fa.comms_burst_mean) == (0.1, 0.2, 5.0)
    assert (fa.occlusion_period_s, fa.occlusion_mean_s, fa.camera_drop_rate) == (20.0, 2.0,
                                                                                 0.05)


# -- in the closed loop -------------------------------------------------------------------


def test_no_faults_no_faults_code():
    with Simulation(_scenario()) as sim:
        assert sim._faults is None and not sim._occluders
        record = sim.step()
        assert record.faults == ()


@pytest.fixture(scope="module")
def faulty(tmp_path_factory):
    """One short run with a fault of every kind acting on something."""
    sc = _scenario("faults.camera_drop_rate=0.2", "faults.comms_loss_rate=0.3",
                   "faults.comms_burst_mean=3", "faults.lidar_dropout_rate=0.05",
                   _intervals({"kind": "occlusion", "robot": "f1", "start_s": 1.0,
                               "end_s": 2.0},
                              {"kind": "motor_stop", "robot": "f2", "start_s": 1.0,
                               "end_s": 2.0},
                              {"kind": "camera_freeze", "robot": "f2", "start_s": 2.2,
                               "end_s": 2.8}))
    summary, run_dir = run_scenario(sc, tmp_path_factory.mktemp("faulty"), plots=False,
                                    record_timing=False)
    return sc, summary, run_dir


def test_each_fault_shows_in_the_logs_of_what_it_acts_on(faulty):
    sc, summary, run_dir = faulty
    cam = read_csv_columns(run_dir / "camera.csv")
    log = read_csv_columns(run_dir / "log.csv")
    faults = read_csv_columns(run_dir / "faults.csv")
    t, fol, det = cam["t_s"], cam["follower"].astype(int), cam["detected"]
    # Camera drops: rows kept, lost, with their cause; and the faults.csv events.
    dropped = cam["loss_cause"] == "dropped"
    assert dropped.sum() == int(np.sum(faults["fault"] == "camera_drop")) > 0
    assert np.all(det[dropped] == 0)
    # The occluding board hides f1's tag (and only f1's) while it stands.
    occluded = (fol == 1) & (t >= 1.0) & (t < 2.0) & ~dropped
    assert occluded.any() and np.all(det[occluded] == 0)
    assert det[(fol == 2) & (t >= 1.0) & (t < 2.0) & ~dropped].mean() > 0.5
    # The stalled drive: f2 does not move over [1, 2) s and moves after.
    f2 = log["robot"] == "f2"
    stall = f2 & (log["t_s"] >= 1.0) & (log["t_s"] <= 2.0)
    assert np.ptp(log["x_m"][stall]) == 0.0 and np.ptp(log["y_m"][stall]) == 0.0
    assert np.ptp(log["x_m"][f2 & (log["t_s"] > 2.0)]) > 0.01
    # The frozen camera repeats its last image: the same detection on every frozen frame.
    frozen = (fol == 2) & (t >= 2.2) & (t < 2.8) & (det == 1)
    assert frozen.sum() >= 3 and np.ptp(cam["est_x_m"][frozen]) == 0.0
    # Lost messages and beam dropouts are events of their links and robots.
    lost = faults["fault"] == "message_loss"
    assert lost.sum() > 0 and set(faults["target"][lost]) <= {
        f"{a}->{b}" for a in ("leader", "f1", "f2") for b in ("leader", "f1", "f2") if a != b}
    assert set(faults["target"][faults["fault"] == "lidar_dropout"]) == {"leader", "f1", "f2"}
    by = summary["faults"]["by_fault"]
    assert summary["faults"]["active"] and summary["faults"]["events"] == len(faults["t_s"])
    assert by["occlusion"]["duration_s"] == pytest.approx(1.0)
    assert by["motor_stop"]["targets"] == {"f2": 1}
    assert by["camera_drop"]["count"] == int(dropped.sum())


def test_same_seed_same_fault_events_and_faults_do_not_shift_each_other():
    base = ("faults.camera_drop_rate=0.2", "faults.occlusion_period_s=1.5",
            "faults.occlusion_mean_s=0.5")

    def events(*extra):
        return [(e.t_s, e.fault, e.target, e.event, e.count)
                for r in _steps(_scenario(*base, *extra, "camera.width_px=160",
                                          "camera.height_px=120")) for e in r.faults]

    first = events()
    assert first and first == events()
    with_more = events("faults.lidar_dropout_rate=0.1", "faults.comms_loss_rate=0.2")
    keep = {"camera_drop", "occlusion"}
    assert [e for e in with_more if e[1] in keep] == [e for e in first if e[1] in keep]


def test_odometry_drift_shows_in_the_followers_estimate():
    """While f1's tag is hidden its belief of the leader runs on odometry: a drive whose
    true wheels differ from what its odometry assumes makes it worse than a clean one."""
    occl_item = {"kind": "occlusion", "robot": "f1", "start_s": 0.5, "end_s": 3.0}

    def worst_error(*items: dict):
        sc = _scenario(_intervals(occl_item, *items), "camera.width_px=160",
                       "camera.height_px=120")
        worst = 0.0
        with Simulation(sc) as sim:
            while not sim.done:
                record = sim.step()
                belief = sim._followers[0].estimator.pose()
                if record.t_s > 1.0 and belief is not None:
                    true = record.truth.relative[0]
                    worst = max(worst, math.hypot(belief[0] - true[0], belief[1] - true[1]))
        return worst

    clean = worst_error()
    drift = worst_error({"kind": "odometry_drift", "robot": "f1", "start_s": 0.0,
                         "end_s": 3.0, "left_radius_error": -0.3, "right_radius_error": 0.3})
    assert drift > clean + 0.05


def test_an_unheard_neighbour_is_at_its_slot_seen_through_the_belief_of_the_leader():
    """With f1 turned 0.2 rad off the formation and f2 not heard from, f1 puts f2 at f2's
    slot relative to the leader through m_l (where f2 is), not at the slot offset in its
    own body frame (0.2 m off, and f2's body then stays in the lidar points)."""
    from vision_transport.control.geometry import relative

    sc = _scenario("camera.width_px=160", "camera.height_px=120")
    with Simulation(sc) as sim:
        agent = sim._followers[0]
        poses = np.array([[0.0, 0.0, 0.0], [-1.4, -0.5, -0.2], [-1.4, 0.5, 0.0]])
        m_l = relative(poses[1], poses[0])
        nb = agent.neighbour_positions(m_l, poses[1], 0.0)
        assert agent._neighbours == [0, 2]
        np.testing.assert_allclose(nb[0], m_l[:2])
        np.testing.assert_allclose(nb[1], relative(poses[1], poses[2])[:2], atol=1e-12)
        assert np.linalg.norm(nb[1] - np.array([0.0, 1.0])) > 0.15


def test_faults_near_names_intervals_events_and_beams(tmp_path):
    from vision_transport.eval.metrics.fault_log import fault_summary, faults_near

    (tmp_path / "faults.csv").write_text(
        "t_s,fault,target,event,count\n"
        "1.0,occlusion,f1,start,1\n1.5,lidar_spurious,leader,event,3\n"
        "1.5,lidar_spurious,f2,event,2\n2.0,camera_drop,f2,event,1\n"
        "3.0,occlusion,f1,end,1\n9.0,message_loss,leader->f1,event,1\n")
    assert faults_near(tmp_path, 2.5) == ("occlusion f1 1.0-3.0 s; lidar_spurious 5 beams; "
                                          "camera_drop f2 x1")
    assert faults_near(tmp_path, 9.0) == "message_loss leader->f1 x1"
    assert faults_near(tmp_path, math.nan) == ""
    by = fault_summary(tmp_path, True, 10.0)["by_fault"]
    assert by["occlusion"] == {"count": 1, "intervals": 1, "duration_s": 2.0,
                               "targets": {"f1": 1}}
    assert by["lidar_spurious"]["count"] == 5
