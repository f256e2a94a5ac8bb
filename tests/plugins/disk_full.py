"""Test plugin: a tracker that logs to a full disk (the kernel's ``/dev/full``: every
write fails with ENOSPC, a real machine error, no mount needed). It behaves like Stanley
until ``after_s`` of simulated time, then writes a line of its log."""

from dataclasses import dataclass

from pathbench.control.trackers.base import TRACKERS
from pathbench.control.trackers.stanley import Stanley


@TRACKERS.register("logs_to_full_disk")
class LogsToFullDisk(Stanley):
    """Stanley that writes its log to a full disk."""

    @dataclass(frozen=True)
    class Params(Stanley.Params):
        after_s: float = 0.5

    def steer(self, obs, path):
        if obs.t >= self.params.after_s:
            with open("/dev/full", "w") as log:
                log.write(f"t={obs.t}\n")
        return super().steer(obs, path)
