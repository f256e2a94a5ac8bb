"""Test plugin: trackers that misbehave on purpose (isolation tests).

``raises`` throws inside the job, ``exits`` kills its worker process with
``os._exit``, ``hangs`` never returns. Each behaves like Stanley until
``after_s`` of simulated time has passed.
"""

import os
import time
from dataclasses import dataclass

from pathbench.control.trackers.base import TRACKERS
from pathbench.control.trackers.stanley import Stanley


class _Faulty(Stanley):
    @dataclass(frozen=True)
    class Params(Stanley.Params):
        after_s: float = 0.5

    def steer(self, obs, path):
        if obs.t >= self.params.after_s:
            self.fault()
        return super().steer(obs, path)


@TRACKERS.register("raises")
class Raises(_Faulty):
    """Raises RuntimeError."""

    def fault(self):
        raise RuntimeError("this tracker always fails")


@TRACKERS.register("exits")
class Exits(_Faulty):
    """Kills its process."""

    def fault(self):
        os._exit(13)


@TRACKERS.register("hangs")
class Hangs(_Faulty):
    """Never returns."""

    def fault(self):
        while True:
            time.sleep(0.05)
