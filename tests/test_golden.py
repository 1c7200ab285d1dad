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
        "a29f14ffde06539a6604c26edfd5e7c79fa660e2bb3d5b195fab3a20592961be",
        "7ef9a9b5f810180cce2676e22704cf1c4277f4a975973fbbb3b5771752cc2ff6",
    ),
    "paper-experiment": (
        "4d78e6a62e9b48d29e20d48a5fca2ce9c568d6366af93a0cfae2ce61dad1288a",
        "9de075778c9e25c93e9b5777457c71f18c694c1485d0888b1008f4a0684eebee",
    ),
    "paper-sim": (
        "1470651ebd4684cf0f73a04666f60b27385f3ea160a833c2a159f2e8a8fbd887",
        "d4308db9d88229e3d11e6e72859e3aa2c26aa75b5a849093ee8e139e71fef9c2",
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
