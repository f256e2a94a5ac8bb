"""A matched baseline for a speed-controller comparison: tune a fixed controller to the same
nominal response as the reference, then let both face the plant changes.

A robustness claim — "the adaptive PID changes less than the PID when the car is 180 kg
heavier" — means something only if the two start from the same nominal performance; a
PID with three times the gains is faster and changes less whatever adapts. The protocol:

1. the reference (e.g. ``adaptive_pid`` as the campaign sets it) runs its campaign's
   nominal job (every ``plant.*`` and ``road.*`` axis neutral: 0, or 1 for a scale);
2. the fixed controller's gains (``kp``, ``ki``; ``kd`` held at its value) are tuned by the
   study's optimiser, SciPy's ``differential_evolution`` with the same rules as the
   equal-budget tuning (:mod:`pathbench.studies.optimiser`: a factor 10 either side of the default
   on a log scale, a first generation of the defaults and a seeded Latin hypercube, an
   exact budget, no polishing), to match the reference's nominal step response::

       J = ln²(T_s / T_s,ref) + ln²(T_r / T_r,ref) + (max(0, OS − OS_ref − 1 %) / 10 %)²
           + (RMS(v − v_ref) / 1 % of the target speed)²

   (settling time T_s, rise time T_r, overshoot OS, and the RMS difference of the two
   speed traces over the whole run; a run that does not settle costs ``100 + …``). The
   trace term matters: the three figures of a fast step are set by ``kp`` and the drive's
   saturation, so without it every ``ki`` from 0.02 to 0.3 matches them exactly (measured),
   and the chosen one would decide how the baseline rejects a load it was never matched
   on;
3. the matched gains go into the campaign as a named variant (``pathbench match … --write
   FILE``, included by the campaign), and both face every plant change it lists.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pathbench.campaign.job import Job
from pathbench.campaign.schema import Campaign
from pathbench.core.errors import ConfigError

#: the step-response figures matched, and the metric names they come from
FIGURES = ("settling_time", "rise_time", "overshoot")


def neutral(axis: str, value: Any) -> bool:
    """Whether a plant or road axis value leaves the car as designed."""
    if not isinstance(value, int | float) or isinstance(value, bool):
        return True
    return float(value) == (1.0 if axis.endswith("_scale") else 0.0)


def nominal_job(campaign: Campaign, label: str) -> Job:
    """The campaign's first job of speed controller ``label`` on the car as designed."""
    labels = []
    for job in campaign.jobs:
        lbl = job.axes.get("speed_controller")
        labels.append(lbl)
        if lbl == label and all(
            neutral(k, v) for k, v in job.axes.items() if k.startswith(("plant.", "road."))
        ):
            return job
    from pathbench.core.registry import suggest

    known = sorted({str(x) for x in labels if x})
    raise ConfigError(
        f"no nominal job of speed controller '{label}' in {campaign.name}",
        key="--reference",
        hint=suggest(label, known),
    )


def with_speed_controller(job: Job, name: str, params: dict[str, float]) -> Job:
    """``job`` with its speed controller replaced (the rest of the spec unchanged)."""
    spec = copy.deepcopy(job.spec)
    spec["speed_controller"] = {"name": name, "params": dict(params)}
    return Job(spec, {**job.axes, "speed_controller": name})


def step_of(job: Job) -> tuple[dict[str, float], np.ndarray]:
    """Rise time [s], settling time [s] and overshoot [%] of the job's closed loop, and its
    speed trace [m/s]."""
    from pathbench.sim.loop import simulate

    res = simulate(job.run_spec())
    return {k: float(res.metrics[k]) for k in FIGURES}, np.asarray(res.trace["v"], float)


def mismatch(
    fig: dict[str, float], ref: dict[str, float], v: np.ndarray, v_ref: np.ndarray, target: float
) -> float:
    """``J`` of the module docstring (0 for an identical response); ``target`` [m/s]."""
    bad = [k for k in ("settling_time", "rise_time") if not math.isfinite(fig[k])]
    if bad:
        return 100.0 + len(bad)
    j = math.log(fig["settling_time"] / ref["settling_time"]) ** 2
    j += math.log(fig["rise_time"] / ref["rise_time"]) ** 2
    j += (max(0.0, fig["overshoot"] - ref["overshoot"] - 1.0) / 10.0) ** 2
    n = min(len(v), len(v_ref))
    rms = float(np.sqrt(np.mean((v[:n] - v_ref[:n]) ** 2))) if n else math.inf
    return j + (rms / (0.01 * target)) ** 2


@dataclass
class Match:
    """The matched gains and the evidence.

    Attributes
    ----------
    reference : str
        The reference's label; ``reference_step`` its nominal figures.
    controller : str
        The tuned controller's registered name; ``gains`` its matched parameters and
        ``step`` their nominal figures, ``objective`` their ``J``.
    evaluations : list of dict
        Every evaluated point (gains, figures, J) in order; ``budget`` their number.
    box : dict
        The search range of each tuned gain.
    """

    reference: str
    controller: str
    reference_step: dict[str, float]
    gains: dict[str, float]
    step: dict[str, float]
    objective: float
    budget: int
    seed: int
    box: dict[str, tuple[float, float]] = field(default_factory=dict)
    evaluations: list[dict[str, Any]] = field(default_factory=list)

    def entry(self) -> dict[str, Any]:
        """The campaign entry of the matched variant."""
        return {
            "speed_controller": self.controller,
            **{k: float(f"{v:.6g}") for k, v in self.gains.items()},
        }

    def at_bound(self) -> list[str]:
        """Tuned gains within 1 % (on the log scale of the search box) of an end of their
        range: the box, not the match, may have decided them."""
        out = []
        for g, (lo, hi) in self.box.items():
            x = math.log(self.gains[g])
            if min(x - math.log(lo), math.log(hi) - x) < 0.01 * math.log(hi / lo):
                out.append(g)
        return out

    def relative_error(self, figure: str = "settling_time") -> float:
        """``matched / reference − 1`` of a nominal figure."""
        return self.step[figure] / self.reference_step[figure] - 1.0


def match_speed_controller(
    campaign: Campaign,
    reference: str,
    controller: str = "pid",
    *,
    tuned: tuple[str, ...] = ("kp", "ki"),
    budget: int = 60,
    population: int = 10,
    seed: int = 0,
) -> Match:
    """Tune ``controller``'s ``tuned`` gains to the nominal response of ``reference``."""
    from dataclasses import asdict

    from scipy.optimize import differential_evolution
    from scipy.stats import qmc

    from pathbench.control.speed import SPEED_CONTROLLERS

    if budget < 2 * population or budget % population:
        raise ConfigError(
            f"must be a multiple of the population ({population}), at least "
            f"{2 * population}; got {budget}",
            key="--budget",
        )
    cls = SPEED_CONTROLLERS.get(controller)
    defaults = asdict(cls.Params())
    for g in tuned:
        if g not in defaults or not defaults[g] > 0:
            raise ConfigError(f"{controller} has no positive gain '{g}' to tune", key="--tune")
    ref_job = nominal_job(campaign, reference)
    ref, v_ref = step_of(ref_job)
    target = float(ref_job.spec["speed_kmh"]) / 3.6
    if not all(math.isfinite(ref[k]) for k in ("settling_time", "rise_time")):
        raise ConfigError(
            f"the reference '{reference}' does not settle on the nominal car: nothing to match",
            key="--reference",
        )
    box = {g: (defaults[g] / 10, defaults[g] * 10) for g in tuned}
    lo = np.log([defaults[g] / 10 for g in tuned])
    hi = np.log([defaults[g] * 10 for g in tuned])
    start = np.log([defaults[g] for g in tuned])
    rest = qmc.LatinHypercube(d=len(tuned), rng=seed).random(population - 1)
    init = np.vstack([start, lo + rest * (hi - lo)])
    evals: list[dict[str, Any]] = []

    def params_of(x: np.ndarray) -> dict[str, float]:
        return {**defaults, **{g: float(np.exp(v)) for g, v in zip(tuned, x, strict=True)}}

    def cost(x: np.ndarray) -> float:
        p = params_of(x)
        fig, v = step_of(with_speed_controller(ref_job, controller, p))
        j = mismatch(fig, ref, v, v_ref, target)
        evals.append({**{g: p[g] for g in tuned}, **fig, "J": j})
        return j

    differential_evolution(
        cost,
        list(zip(lo, hi, strict=True)),
        init=init,
        maxiter=budget // population - 1,
        tol=0.0,
        atol=-1.0,
        polish=False,
        rng=seed,
    )
    best = min(evals, key=lambda e: e["J"])
    gains = {k: float(v) for k, v in defaults.items() if isinstance(v, int | float)}
    gains.update({g: best[g] for g in tuned})
    return Match(
        reference,
        controller,
        ref,
        gains,
        {k: best[k] for k in FIGURES},
        best["J"],
        len(evals),
        seed,
        box,
        evals,
    )
