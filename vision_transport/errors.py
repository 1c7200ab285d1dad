"""The package's exception hierarchy.

Library code raises these and never prints or exits; the CLI turns a
:class:`ConfigError` into one line on stderr and exit status 2.
"""

from __future__ import annotations


class VisionTransportError(Exception):
    """Base class of every error this package raises on purpose."""


class ConfigError(VisionTransportError):
    """Bad user input: a scenario file, a ``--set`` override or a CLI value.

    Attributes:
        source: the file (or ``--set``/``<cli>``) the bad value came from.
        key: dotted path of the offending key, e.g. ``camera.delta_c_rad``; may be empty.
        problem: what is wrong, in a few words.
    """

    def __init__(self, source: str, key: str, problem: str) -> None:
        self.source = str(source)
        self.key = key
        self.problem = problem
        where = f"{self.source}: {key}: " if key else f"{self.source}: "
        super().__init__(where + problem)


class TruthSealedError(VisionTransportError):
    """Ground truth was read (or written) while the robots' software runs."""


class Terminated(BaseException):
    """SIGTERM, raised in the main thread by the CLI's handler (and in a study's worker
    processes by theirs), so that a terminated command unwinds exactly as an interrupted
    one (KeyboardInterrupt): every ``with`` block cleans up, nothing half-written stays.

    A BaseException like KeyboardInterrupt, so that ``except Exception`` does not swallow
    it; the CLI turns it into one line on stderr and exit status 143.
    """
