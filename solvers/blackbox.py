"""Black-box optimizers of the thesis's continuous model (Pub4; :mod:`cpo.generators.pub4`):
FST-PSO and Bayesian optimization as the paper ran them, and CMA-ES. Each maximizes the
number of control points a configuration of n cameras (theta, phi, h) covers under the
instance's validity rule, and returns the settled Result of its best configuration (its
coverage re-evaluated from the cameras' geometry with the instance's rule).

* ``fst-pso``: fst-pso's FuzzyPSO with ``set_swarm_size(30)`` and 100 iterations, the best of
  10 runs; it minimizes, so the fitness is -coverage minus 1e-9 x a tiny function of x (it
  divides by the spread of fitness values, which is 0 when every particle ties). fst-pso
  draws from Python's ``random`` module: each run seeds it from the call's seed and the
  previous state is restored afterwards.
* ``bo``: bayesian-optimization's BayesianOptimization, 50 random + 300 guided steps with
  sequential domain reduction (``minimum_window``), a fixed ``random_state``; its Gaussian
  process fit dominates its time, so the run stops at the deadline.
* ``cma``: cma's CMA-ES with IPOP restarts; theta is unbounded and wrapped, phi and h boxed.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import math
import random
import time
from dataclasses import dataclass

import numpy as np

from cpo.core.errors import InputError
from cpo.generators.pub4 import model_of
from cpo.models.problem import Model, ModelKind

from .details import BlackBoxDetails
from .options import Context
from .registry import MethodBase, method
from .result import Result, Status
from .settle import settle


@dataclass(frozen=True)
class FstPsoOptions:
    """swarm, iterations, runs (best of): the paper's 30, 100, 10; validity: the instance's
    rule (None) or literal / drop / repair."""

    swarm: int = 30
    iterations: int = 100
    runs: int = 10
    validity: str | None = None


@dataclass(frozen=True)
class BoOptions:
    """init_points and n_iter: the paper's 50 random and 300 guided steps; minimum_window:
    the sequential domain reduction's smallest window (a share of each variable's range);
    validity as for fst-pso."""

    init_points: int = 50
    n_iter: int = 300
    minimum_window: float = 0.05
    validity: str | None = None


@dataclass(frozen=True)
class CmaOptions:
    """sigma0: initial step as a share of each range; restarts: IPOP restarts; max_evals:
    evaluations per run (None: cma's default); validity as for fst-pso."""

    sigma0: float = 0.3
    restarts: int = 4
    max_evals: int | None = None
    validity: str | None = None


class _Evaluations:
    """Counts evaluations, keeps the best configuration, and stops at the deadline."""

    def __init__(self, model, validity, ctx: Context, n: int):
        self.model, self.validity, self.ctx, self.n = model, validity, ctx, n
        self.count, self.best_x, self.best_v, self.trace = 0, None, -1.0, []

    def __call__(self, x) -> float:
        x = np.asarray(x, dtype=np.float64).reshape(self.n, 3).copy()
        x[:, 0] = np.mod(x[:, 0], 2 * math.pi)
        lo, hi = self.model.bounds[:, 0], self.model.bounds[:, 1]
        x[:, 1:] = np.clip(x[:, 1:], lo[1:], hi[1:])
        v = self.model.score(x, self.validity, self.ctx.seed)
        self.count += 1
        if v > self.best_v:
            self.best_v, self.best_x = v, x.copy()
            self.trace.append({"evaluation": self.count, "value": v, "t_s": round(self.ctx.deadline.elapsed(), 3)})
            self.ctx.progress.update(incumbent=v, note=f"{self.count} evaluations")
        return v


def _bounds(model, n):
    b = np.tile(model.bounds, (n, 1))
    return b[:, 0], b[:, 1]


class _Spent(Exception):
    """Raised by a fitness function once the call's deadline has passed."""


def _run_fstpso(ev: _Evaluations, opts: FstPsoOptions, lo, hi) -> None:
    with contextlib.redirect_stdout(io.StringIO()):  # it prints a banner when imported
        from fstpso import FuzzyPSO

    def fitness(x):
        if ev.ctx.deadline.expired():  # ends FuzzyPSO's own loop (its max_iter is not looked at by a clock)
            raise _Spent
        return -ev(x) - 1e-9 * float(np.sum((np.asarray(x) - lo) / (hi - lo)))

    state = random.getstate()
    try:
        for run in range(opts.runs):
            if ev.ctx.deadline.expired():
                break
            random.seed(ev.ctx.seed * 1000 + run)
            with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
                pso = FuzzyPSO()  # prints its banner
                pso.set_search_space(np.stack([lo, hi], axis=1).tolist())
                pso.set_fitness(fitness, skip_test=True)
                pso.set_swarm_size(opts.swarm)
                try:
                    pso.solve_with_fstpso(max_iter=opts.iterations)
                except _Spent:
                    break
    finally:
        random.setstate(state)


def _run_bo(ev: _Evaluations, opts: BoOptions, lo, hi) -> None:
    from bayes_opt import BayesianOptimization, SequentialDomainReductionTransformer

    names = [f"x{i:02d}" for i in range(len(lo))]
    pbounds = {k: (float(a), float(b)) for k, a, b in zip(names, lo, hi, strict=True)}
    transformer = SequentialDomainReductionTransformer(
        minimum_window=[opts.minimum_window * (b - a) for a, b in zip(lo, hi, strict=True)]
    )
    bo = BayesianOptimization(
        f=None,
        pbounds=pbounds,
        random_state=ev.ctx.seed,
        verbose=0,
        bounds_transformer=transformer,
        allow_duplicate_points=True,
    )
    rng = np.random.default_rng(ev.ctx.seed)
    for step in range(opts.init_points + opts.n_iter):
        if ev.ctx.deadline.expired():  # looked at before every step (its GP fit and evaluation)
            break
        if step < opts.init_points:
            params = {k: float(rng.uniform(*pbounds[k])) for k in names}
        else:
            params = bo.suggest()
        x = np.array([params[k] for k in names])
        bo.register(params=params, target=ev(x))


def _run_cma(ev: _Evaluations, opts: CmaOptions, lo, hi) -> None:
    import cma

    scale = hi - lo
    x0 = (lo + hi) / 2

    def f(z):
        if ev.ctx.deadline.expired():  # ends cma's generation and its restarts at once
            raise _Spent
        return -ev(lo + np.asarray(z) * scale)

    lb = np.zeros(len(lo))
    lb[0::3] = -np.inf  # theta is unbounded and wrapped
    ub = np.ones(len(lo))
    ub[0::3] = np.inf
    cma_opts = {
        "bounds": [lb.tolist(), ub.tolist()],
        "seed": int(ev.ctx.seed) + 1,
        "verbose": -9,
        "verb_log": 0,
        "verb_disp": 0,
        "termination_callback": lambda _es: ev.ctx.deadline.expired(),
    }
    if opts.max_evals:
        cma_opts["maxfevals"] = opts.max_evals
    with contextlib.redirect_stdout(io.StringIO()), contextlib.suppress(_Spent):
        cma.fmin2(f, ((x0 - lo) / scale).tolist(), opts.sigma0, options=cma_opts, restarts=opts.restarts)


RUNNERS = {"fst-pso": _run_fstpso, "bo": _run_bo, "cma": _run_cma}


def _runner(name: str):
    def run(instance, spec: Model, opts, ctx: Context) -> Result:

        model = model_of(instance)
        validity = opts.validity or model.params.validity
        if validity not in ("literal", "drop", "repair"):
            raise InputError(f"{name}: validity must be literal, drop or repair, got {validity!r}")
        t = time.perf_counter()
        ev = _Evaluations(model, validity, ctx, spec.n)
        lo, hi = _bounds(model, spec.n)
        RUNNERS[name](ev, opts, lo, hi)
        t_opt = time.perf_counter() - t
        cspec = dataclasses.replace(spec, continuous=True, exact_n=validity == "literal")
        params = {"n": spec.n, **dataclasses.asdict(opts), "validity": validity, "time_limit": ctx.deadline.user_limit}
        extra = {
            "evaluations": ev.count,
            "trace": ev.trace,
            "best_score": ev.best_v,
            "r": model.r,
        }
        cut = [f"evaluations ({ev.count} made)"] if ctx.deadline.expired() else []
        if ev.best_x is None or ev.best_v <= 0:
            return settle(
                instance,
                cspec,
                method=name,
                cameras=(),
                status=Status.TIME_LIMIT if cut else Status.ERROR,
                solved=False,
                started=ctx.deadline.start,
                seed=ctx.seed,
                params=params,
                extra=extra | {"solver_message": f"no valid configuration in {ev.count} evaluations"},
                cut=cut,
            )
        cams = model.cameras(ev.best_x, validity, ctx.seed)
        return settle(
            instance,
            cspec,
            method=name,
            cameras=cams,
            status=Status.FEASIBLE,
            gap=ctx.gap,
            started=ctx.deadline.start,
            seed=ctx.seed,
            params=params,
            extra=extra,
            claimed_objective=ev.best_v,
            timings={"optimize": round(t_opt, 3)},
            cut=cut,
        )

    return run


class BlackBox(MethodBase):
    """A black-box optimizer of the thesis's continuous model (:mod:`cpo.generators.pub4`)."""

    family, models, stochastic = "continuous", (ModelKind.MAX_COVERAGE_CONTINUOUS, ModelKind.MAX_COVERAGE), True
    details = BlackBoxDetails

    def run(self, instance, spec: Model, options, ctx: Context) -> Result:
        return _runner(self.name)(instance, spec, options, ctx)


@method
class FstPso(BlackBox):
    """FST-PSO on the thesis's continuous model (Pub4: swarm 30, 100 iterations, best of 10)"""

    name, options = "fst-pso", FstPsoOptions


@method
class Bo(BlackBox):
    """Bayesian optimization on the thesis's continuous model (Pub4: 50 random + 300 guided)"""

    name, options = "bo", BoOptions


@method
class Cma(BlackBox):
    """CMA-ES with IPOP restarts on the thesis's continuous model"""

    name, options = "cma", CmaOptions
