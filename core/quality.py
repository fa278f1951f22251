"""Quality functions t(e, k): the value of a point seen by k cameras (Bogaerts et al. 2019).

A quality is given by its marginal values m_1, m_2, ..., m_K: a point seen k times is worth
f(k) = m_1 + ... + m_min(k, K) (f(0) = 0, constant after K). With every m_k >= 0 the
objective sum_j w_j f(views_j) is monotone; it is submodular exactly when f is concave, i.e.
m_1 >= m_2 >= ... (then greedy keeps its 1 - 1/e guarantee and the k-coverage MIP needs
no binary variables per view). Families:

* :func:`at_least` k: "seen by >= k cameras" (m = (0, ..., 0, 1)); for k >= 2 it is not
  concave, hence not submodular;
* :func:`clipped` k: views counted up to k, each worth 1/k (m = (1/k, ..., 1/k)), concave;
* :func:`random_decreasing`: the paper's family s_1 > ... > s_K > 0 summing to 1, drawn
  from a seed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cpo.core.errors import InputError


@dataclass(frozen=True)
class Quality:
    """marginals: (m_1, ..., m_K), each >= 0, not all 0; name: how it was made."""

    marginals: tuple[float, ...]
    name: str = "custom"

    def __post_init__(self):
        m = np.asarray(self.marginals, dtype=float)
        if m.ndim != 1 or len(m) == 0 or not np.all(np.isfinite(m)):
            raise InputError(f"a quality needs a non-empty list of finite marginal values, got {self.marginals}")
        if np.any(m < 0) or m.sum() <= 0:
            raise InputError(f"marginal values must be >= 0 and not all 0 (a monotone quality), got {self.marginals}")

    @property
    def values(self) -> tuple[float, ...]:
        """f(1), ..., f(K): the view_values of a k-coverage model."""
        return tuple(float(v) for v in np.cumsum(self.marginals))

    @property
    def submodular(self) -> bool:
        """Whether the objective is monotone submodular (the marginals do not increase)."""
        return bool(np.all(np.diff(np.asarray(self.marginals, float)) <= 1e-12))

    def check(self) -> dict:
        """What holds for this quality: {"monotone": True, "submodular": ..., "why": ...}."""
        m = np.asarray(self.marginals, float)
        bad = np.flatnonzero(np.diff(m) > 1e-12)
        why = (
            "the marginal values do not increase"
            if not len(bad)
            else f"m_{bad[0] + 2} = {m[bad[0] + 1]:g} > m_{bad[0] + 1} = {m[bad[0]]:g}: a view is worth more "
            "than the one before, so greedy has no 1 - 1/e guarantee"
        )
        return {"monotone": True, "submodular": self.submodular, "why": why}

    def value(self, views: np.ndarray) -> np.ndarray:
        """f(views) for an array of view counts."""
        f = np.concatenate([[0.0], np.cumsum(self.marginals)])
        return f[np.minimum(np.asarray(views, dtype=np.int64), len(f) - 1)]

    def concave_majorant(self) -> Quality:
        """The least concave f~ >= f with f~(0) = 0 and the same f(K): the submodular
        surrogate a greedy uses for a non-submodular quality (itself when submodular)."""
        if self.submodular:
            return self
        f = np.concatenate([[0.0], np.cumsum(self.marginals)])
        hull = [0]  # upper hull of the points (k, f(k)), k = 0..K
        for k in range(1, len(f)):
            while len(hull) >= 2:
                a, b = hull[-2], hull[-1]
                if (f[b] - f[a]) * (k - a) <= (f[k] - f[a]) * (b - a):
                    hull.pop()
                else:
                    break
            hull.append(k)
        g = np.interp(np.arange(len(f)), hull, f[hull])
        return Quality(tuple(float(x) for x in np.diff(g)), f"concave majorant of {self.name}")


MAX_VIEWS = 10_000  # a quality's K: more views than any design has cameras


def _check_k(name: str, k: int) -> None:
    if not 1 <= k <= MAX_VIEWS:
        raise InputError(f"{name} needs 1 <= k <= {MAX_VIEWS:,} (the views a point can count), got {k}")


def at_least(k: int) -> Quality:
    """A point counts (value 1) when at least k cameras see it."""
    _check_k("at_least", k)
    return Quality(tuple([0.0] * (k - 1) + [1.0]), f"seen by >= {k}")


def clipped(k: int) -> Quality:
    """Views counted up to k, each worth 1 / k (f(k) = 1)."""
    _check_k("clipped", k)
    return Quality(tuple([1.0 / k] * k), f"views clipped at {k}")


def random_decreasing(seed: int, k: int = 6) -> Quality:
    """The paper's family: s_1 > s_2 > ... > s_k > 0 with sum 1, drawn from ``seed``
    (k uniform draws sorted in decreasing order and normalized; redrawn on ties)."""
    _check_k("random_decreasing", k)
    if seed < 0:
        raise InputError(f"random_decreasing needs a seed >= 0, got {seed}")
    rng = np.random.default_rng(seed)
    while True:
        s = np.sort(rng.uniform(0.0, 1.0, k))[::-1]
        if s[-1] > 0 and np.all(np.diff(s) < 0):
            s = s / s.sum()
            return Quality(tuple(float(x) for x in s), f"random s1..s{k} (seed {seed})")


def parse(text: str) -> Quality:
    """A quality from the command line: ``at-least:2``, ``clipped:3``, ``random:SEED[:K]``
    or marginal values ``0.5,0.3,0.2``."""
    t = text.strip()
    try:
        if t.startswith("at-least:"):
            return at_least(int(t.split(":", 1)[1]))
        if t.startswith("clipped:"):
            return clipped(int(t.split(":", 1)[1]))
        if t.startswith("random:"):
            parts = t.split(":")
            return random_decreasing(int(parts[1]), int(parts[2]) if len(parts) > 2 else 6)
        if t.count(",") >= MAX_VIEWS:
            raise InputError(f"quality {text[:40]!r}...: more than {MAX_VIEWS:,} marginal values")
        return Quality(tuple(float(v) for v in t.split(",")), "marginals " + t)
    except InputError:
        raise
    except (ValueError, OverflowError):
        raise InputError(
            f"quality {text!r}: expected at-least:K, clipped:K, random:SEED[:K] or marginal values like 0.5,0.3,0.2"
        ) from None


def greedy_marginals(spec) -> np.ndarray | None:
    """The marginal values a greedy ranks by: None for max coverage; k-coverage: f's own, or
    for a non-concave f (no 1 - 1/e guarantee) those of its least concave majorant, whose
    gains are never all zero (with f = "seen by >= 2" every first camera would gain 0)."""
    if spec.kind != "k-coverage":
        return None
    return np.asarray(Quality(tuple(spec.marginal_values)).concave_majorant().marginals)


def quality_check(spec) -> dict:
    """{"quality": {"monotone", "submodular", "why"}} for a k-coverage model, else {}."""
    if spec.kind != "k-coverage":
        return {}
    return {"quality": Quality(tuple(float(v) for v in spec.marginal_values)).check()}


def quality_label(view_values) -> str | None:
    """ "seen by >= K" for the quality f(k) = [k >= K] (view values 0, ..., 0, 1), else None."""
    v = [float(x) for x in view_values]
    if v and v[-1] == 1.0 and all(x == 0.0 for x in v[:-1]):
        return f"seen by >= {len(v)}"
    return None
