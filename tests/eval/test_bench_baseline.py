"""bench baseline: the same commands on an earlier commit's code and on this checkout's."""

from __future__ import annotations

import subprocess

import pytest

from vision_transport.cli import main
from vision_transport.errors import ConfigError
from vision_transport.eval.benchmarks.baseline import (
    ROOT,
    bench_baseline,
    format_bench_baseline,
)


def _checkout() -> bool:
    return subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True,
                          check=False).returncode == 0


pytestmark = pytest.mark.skipif(not _checkout(), reason="needs a git checkout")


def test_against_head_both_codes_run_the_same_loop():
    """HEAD against this checkout: one short bench loop each, in a worktree of HEAD that
    is removed afterwards; same code (without local changes), same tag loss."""
    before = subprocess.run(["git", "-C", str(ROOT), "worktree", "list"], capture_output=True,
                            text=True, check=True).stdout
    result = bench_baseline("HEAD", scenarios=("paper-experiment",), rounds=1, duration_s=1.0,
                            core=None)
    after = subprocess.run(["git", "-C", str(ROOT), "worktree", "list"], capture_output=True,
                           text=True, check=True).stdout
    assert after == before
    loop = result["loop"]["paper-experiment"]
    base, new = loop["baseline"][0], loop["new"][0]
    assert base["real_time_factor"] > 0 and new["real_time_factor"] > 0
    assert loop["ratios"] == [new["real_time_factor"] / base["real_time_factor"]]
    if not result["new"]["dirty"]:
        assert base["tag_loss_rate"] == new["tag_loss_rate"]
        assert base["window_frames"] == new["window_frames"]
    assert result["baseline"]["commit"] == result["new"]["commit"]
    assert result["tune"] is None
    lines = format_bench_baseline(result)
    assert "paper-experiment: real-time factor" in lines[1]


def test_an_unknown_revision_is_a_config_error(capsys):
    with pytest.raises(ConfigError):
        bench_baseline("no-such-revision-x")
    assert main(["bench", "baseline", "no-such-revision-x"]) == 2
    assert "REV" in capsys.readouterr().err


def test_the_controller_rounds_time_both_codes_alike():
    """rounds=0 runs no loop; one controller round each on HEAD and this checkout gives
    every median of both and their ratios, and the lines say them."""
    pytest.importorskip("numba", reason="the compiled figures need the extra 'fast'")
    result = bench_baseline("HEAD", rounds=0, controller_rounds=1, controller_repeats=30,
                            core=None)
    assert result["loop"] == {} and result["tune"] is None
    ctl = result["controller"]
    base, new = ctl["baseline"][0], ctl["new"][0]
    for run in (base, new):
        assert run["follower"] > 0 and run["follower_jit"] > 0 and run["leader"] > 0
    assert ctl["ratios"]["follower_jit"] == [new["follower_jit"] / base["follower_jit"]]
    leader_new = new["leader_jit"] if new["leader_jit"] is not None else new["leader"]
    assert ctl["ratios"]["leader"] == [leader_new / base["leader"]]
    text = "\n".join(format_bench_baseline(result))
    assert "follower step, compiled:" in text and "leader step:" in text


def test_negative_rounds_are_refused():
    from vision_transport.errors import VisionTransportError

    with pytest.raises(VisionTransportError):
        bench_baseline("HEAD", rounds=-1)
