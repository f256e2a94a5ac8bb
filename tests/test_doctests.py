"""The examples in the docstrings of the core public functions run as written (python-control's
style: an example is a test)."""

from __future__ import annotations

import doctest
import importlib

import pytest

#: modules whose docstrings carry examples
MODULES = ("pathbench.core.jsonio", "pathbench.core.registry", "pathbench.sim.runspec",
           "pathbench.sim.loop", "pathbench.model.courses", "pathbench.model.path",
           "pathbench.model.vehicle.params", "pathbench.model.vehicle_files",
           "pathbench.control.trackers.base", "pathbench.campaign.schema",
           "pathbench.execution.runner", "pathbench.studies.verdicts",
           "pathbench.studies.summary", "pathbench.studies.optimiser", "pathbench.sim.controller",
           "pathbench.studies.robust", "pathbench.studies.conditions",
           "pathbench.control.trackers.mpc_qp", "pathbench.core.fmath")  # fmt: skip


@pytest.mark.parametrize("name", MODULES)
def test_the_examples_run(name):
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.attempted > 0, f"{name} has no examples"
    assert result.failed == 0
