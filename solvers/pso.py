"""LH-RPSO (the thesis's Latin-hypercube resampling particle swarm, spec section 9) for max
coverage: a particle is n real pose indices in [0, P), rounded to poses; inertia w = 0.8,
cognitive c1 = 0.6, social c2 = 1.2; particles start, and are resampled when the swarm's
diversity falls below a threshold, from a Latin hypercube over [0, P) split into n strata
(dimension d draws from stratum d); 50 particles x 500 iterations as in the thesis's code
(30 x 1000 in the paper)."""

from __future__ import annotations

from dataclasses import dataclass

import numba as nb
import numpy as np
import scipy.sparse as sp
from typing_extensions import override

from cpo.core.errors import InputError

from .heuristics import MC_KINDS, Heuristic, complete_greedily, whole_budgets
from .registry import method


@nb.njit(cache=True)
def _fitness(indptr, indices, w, x, views):
    """Covered weight of the poses round(x) (duplicates count once)."""
    n_p = len(indptr) - 1
    total = 0.0
    for d in range(len(x)):
        p = min(max(int(x[d] + 0.5), 0), n_p - 1)
        for t in range(indptr[p], indptr[p + 1]):
            j = indices[t]
            if views[j] == 0:
                total += w[j]
            views[j] += 1
    for d in range(len(x)):
        p = min(max(int(x[d] + 0.5), 0), n_p - 1)
        for t in range(indptr[p], indptr[p + 1]):
            views[indices[t]] -= 1
    return total


@nb.njit(cache=True)
def _evaluate(indptr, indices, w, X, out, views):
    for i in range(X.shape[0]):
        out[i] = _fitness(indptr, indices, w, X[i], views)


def _latin(rng: np.random.Generator, m: int, n: int, P: int) -> np.ndarray:
    """m particles, dimension d uniform in stratum d of [0, P) split into n strata, the m
    particles spread over m sub-strata of each stratum (a Latin hypercube)."""
    width = P / n
    out = np.empty((m, n))
    for d in range(n):
        sub = (rng.permutation(m) + rng.random(m)) / m
        out[:, d] = d * width + sub * width
    return np.minimum(out, P - 1)


def lh_rpso(
    A: sp.csc_matrix,
    weights: np.ndarray,
    n: int,
    particles: int = 50,
    iterations: int = 500,
    inertia: float = 0.8,
    c1: float = 0.6,
    c2: float = 1.2,
    diversity: float = 0.01,
    seed: int = 0,
    deadline=None,
):
    """Returns (pose ids of the best particle, stats). The budget is ``iterations``;
    ``deadline`` (a :class:`cpo.core.timing.Deadline`) is only the caller's outer cap
    (stats["time_limit_hit"])."""
    hit = False
    A = sp.csc_matrix(A)
    rng = np.random.default_rng(seed)
    P = A.shape[1]
    w = np.asarray(weights, np.float64)
    ip, ix = A.indptr.astype(np.int64), A.indices.astype(np.int64)
    views = np.zeros(A.shape[0], np.int64)
    X = _latin(rng, particles, n, P)
    V = np.zeros_like(X)
    f = np.empty(particles)
    _evaluate(ip, ix, w, X, f, views)
    pbest, pbest_f = X.copy(), f.copy()
    g = int(np.argmax(f))
    gbest, gbest_f = X[g].copy(), float(f[g])
    resamples = 0
    vmax = P / n
    done = 0
    for _ in range(iterations):
        if deadline is not None and deadline.expired():
            hit = True
            break
        done += 1
        r1, r2 = rng.random(X.shape), rng.random(X.shape)
        V = inertia * V + c1 * r1 * (pbest - X) + c2 * r2 * (gbest - X)
        np.clip(V, -vmax, vmax, out=V)
        X = np.clip(X + V, 0, P - 1)
        _evaluate(ip, ix, w, X, f, views)
        better = f > pbest_f
        pbest[better], pbest_f[better] = X[better], f[better]
        g = int(np.argmax(pbest_f))
        if pbest_f[g] > gbest_f:
            gbest, gbest_f = pbest[g].copy(), float(pbest_f[g])
        spread = np.mean(np.linalg.norm(X - X.mean(axis=0), axis=1)) / (P * np.sqrt(n))
        if spread < diversity:
            keep = int(np.argmax(f))
            fresh = _latin(rng, particles, n, P)
            fresh[keep] = X[keep]
            X, V = fresh, np.zeros_like(X)
            resamples += 1
    sel = sorted({min(max(int(v + 0.5), 0), P - 1) for v in gbest})
    return sel, {
        "value": gbest_f,
        "resamples": resamples,
        "particles": particles,
        "iterations": done,
        "time_limit_hit": hit,
    }


@dataclass(frozen=True)
class PsoOptions:
    """particles and iterations of the swarm (the thesis's code: 50 x 500)."""

    particles: int = 50
    iterations: int = 500

    def __post_init__(self):
        whole_budgets("lh-rpso", particles=self.particles, iterations=self.iterations)
        if self.particles < 2:
            raise InputError(
                f"lh-rpso: need >= 2 particles and >= 1 iteration, got {self.particles}, {self.iterations}"
            )


@method
class LhRpso(Heuristic):
    """Latin-hypercube resampling PSO (w 0.8, c1 0.6, c2 1.2)"""

    name, models, options, stochastic, one_per_position = "lh-rpso", MC_KINDS, PsoOptions, True, False

    @override
    def search(self, instance, spec, options, ctx):
        A, w, n = instance.visibility, instance.weights, spec.n
        sel, stats = lh_rpso(A, w, n, options.particles, options.iterations, seed=ctx.seed, deadline=ctx.deadline)
        if len(sel) < n:
            stats["completed_greedily"] = n - len(sel)
            sel = complete_greedily(A, w, sel, n)
        return sel, stats
