"""The controller benchmark runs and reports its keys (timings are not checked)."""

from vision_transport.eval.benchmarks.controller import bench_controller, format_bench


def test_bench_controller_keys():
    r = bench_controller(repeats=3, seed=1)
    for key in ("leader_step_us", "leader_step_jit_us", "follower_step_us",
                "follower_reference_us", "scaling", "ratio_1000_100", "meets_targets",
                "follower_terms"):
        assert key in r
    for key in ("median", "iqr", "mean", "std", "n"):
        assert key in r["follower_step_us"]
    assert set(r["scaling"]) == {"10", "100", "1000"}
    assert r["scaling"]["1000"]["terms"] == r["follower_terms"] + 3000
    lines = format_bench(r)
    assert any("t(1000)/t(100)" in line for line in lines)


def test_bench_controller_times_the_compiled_step_beside_the_numpy_one(monkeypatch):
    from vision_transport.eval.benchmarks import controller as bench

    r = bench_controller(repeats=3, seed=1)
    assert bench.jit_available()  # make test installs the extra 'fast'
    assert r["follower_step_jit_us"]["n"] == 3
    assert r["leader_step_jit_us"]["n"] == 3  # the leader's compiled step, same pool
    assert set(r["scaling_jit"]) == {"10", "100", "1000"}
    assert r["meets_targets"]["follower_step_jit_median_us"] in (True, False)
    assert any("compiled (method 'jit')" in line for line in format_bench(r))
    assert any(line.startswith("leader step, compiled (method 'jit'):  median")
               for line in format_bench(r))
    monkeypatch.setattr(bench, "jit_available", lambda: False)
    r = bench_controller(repeats=2, seed=1)
    assert r["follower_step_jit_us"] is None and r["scaling_jit"] is None
    assert r["leader_step_jit_us"] is None
    assert any("extra 'fast' (numba) is not installed" in line for line in format_bench(r))
