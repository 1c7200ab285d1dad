"""Golden logs: the first 20 s of every built-in scenario, seed 0, ``--no-timing``, with
``plant.model = "ideal"`` (the built-ins' own default is the drive plant since issue 30;
the ideal plant reproduces the logs from before the plant existed, byte for byte).

Refactoring must not change behaviour. These hashes were recorded before the codebase
was reorganised; a change that alters a log on purpose re-records them in a commit of
its own whose message says what changed and gives the dev-layout figures before and
after (CONTRIBUTING.md, "Golden logs").
"""

from __future__ import annotations

import hashlib

import pytest

from vision_transport.cli import main
from vision_transport.config import builtin_names

#: sha256 of (log.csv, camera.csv) per built-in scenario.
GOLDEN = {
    "open-field": (
        "3b355271e66fdfd4f6c316940ba910d89e544e362462fdeb7b6c30843543cf89",
        "283b24ea9d722c2402e1089a72ab1166c003eb8b4cf44a29a0d3cafa8cbc9d03",
    ),
    "paper-experiment": (
        "7db992c1cc4d848eba3bd6dc6ab18b3d01fc50fdeec6786d46e73687a33bc73d",
        "5ff4b7bfe985f0a8a08ec4189df4c7b412703e7ba077a4e1a9097472441aa936",
    ),
    "paper-sim": (
        "1afa60bbc9c36bf6a8ab231539d06772c8cf0a9928fad8a113673ed8d4dc6d66",
        "e803ff5d117f6537555dfacda0b002c14901a5f72f27ad2c20147e974ad0ae23",
    ),
}


def _sha256(path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_every_builtin_has_a_golden_record():
    assert sorted(builtin_names()) == sorted(GOLDEN)


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(GOLDEN))
def test_first_20_s_are_byte_identical(name, tmp_path):
    out = tmp_path / name
    code = main(["run", name, "--seed", "0", "--duration", "20", "--no-timing",
                 "--no-plots", "--set", "plant.model=ideal", "--out", str(out)])
    assert code == 0
    assert (_sha256(out / "log.csv"), _sha256(out / "camera.csv")) == GOLDEN[name]
