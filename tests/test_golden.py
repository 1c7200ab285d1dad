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
        "1dcc362898a8d4095c28be81ac58c733a32cc96020f6b836a8b35efb4747e06c",
        "0f3b006e73c7c2b6605a9f05773c38667e015fda65fcbb46ab7c76ceb3362403",
    ),
    "paper-experiment": (
        "4d78e6a62e9b48d29e20d48a5fca2ce9c568d6366af93a0cfae2ce61dad1288a",
        "2944e9a93cd7f38accef66fab31a1483ee9faa94b37692292fcc9dbe66ac90c4",
    ),
    "paper-sim": (
        "46de52d935fa45c661d85173a105774d65fb473365febaaa64c49e003e74ae8f",
        "ac4d8b1593debe966d1a19ec27a14c42f9ad1dbe09d580c83211c3ba4af49ff3",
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
