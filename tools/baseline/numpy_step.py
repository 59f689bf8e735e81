#!/usr/bin/env python3
"""The baselines of issues 5 and 9, written the way a NumPy user would write them.

Issue 5 quotes "filterpy's `systematic_resample` plus a NumPy gather ≈ 320 ns per particle", and
issue 9 "NumPy + filterpy ≈ 470 ns per particle-step", both "measured here". This script
measures both on the machine it runs on, so that mcl's figures can be set beside them from the
same minutes (docs/performance.md, twelfth session):

* ``resample``: ``filterpy.monte_carlo.systematic_resample(w)`` (its index loop runs in Python),
  then ``x[idx], y[idx], theta[idx]``; ns per particle.
* ``step``: issue 9's workload, vectorised over the particles as NumPy allows: the odometry
  model's sampler (Probabilistic Robotics table 5.6, alphas 0.05, 0.001, 0.05, 0.01), K = 6
  range-bearing log-likelihoods with known correspondence (sigma_r 0.1 m, sigma_phi 0.05 rad),
  a log-sum-exp normalisation, and filterpy's systematic resample with the gather, every step;
  ns per particle-step. The world is `mcl bench`'s: landmarks on a circle of radius 8 m, the
  robot starting at (0, -3, 0) and driving (rot1, trans, rot2) = (0.02, 0.1, 0.02) per step.

Usage (tools/baseline/requirements.txt pins the versions measured):

    python3 -m venv venv && venv/bin/pip install -r tools/baseline/requirements.txt
    venv/bin/python tools/baseline/numpy_step.py [--particles 1000,100000,1000000] [--steps 5]

Prints one JSON object: {"runs": [{"particles": N, "resample_ns": ..., "step_ns": ...}, ...]},
each figure the best of ``--repeats`` timings (the best, not the median: a Python baseline's
noise is all on one side).
"""

import argparse
import json
import time

import numpy as np
from filterpy.monte_carlo import systematic_resample

ALPHAS = (0.05, 0.001, 0.05, 0.01)
SIGMA_R, SIGMA_PHI = 0.1, 0.05
CONTROL = (0.02, 0.1, 0.02)
RADIUS = 8.0


def wrap(a):
    """Angles to [-pi, pi)."""
    return (a + np.pi) % (2.0 * np.pi) - np.pi


def landmarks(k):
    a = 2.0 * np.pi * np.arange(k) / k
    return RADIUS * np.cos(a), RADIUS * np.sin(a)


def sample_odometry(rng, x, y, th, control):
    """Table 5.6 of the book, vectorised: the noisy increments, then the pose update."""
    rot1, trans, rot2 = control
    a1, a2, a3, a4 = ALPHAS
    n = x.shape[0]
    r1 = rot1 - rng.normal(0.0, np.sqrt(a1 * rot1**2 + a2 * trans**2), n)
    tr = trans - rng.normal(0.0, np.sqrt(a3 * trans**2 + a4 * (rot1**2 + rot2**2)), n)
    r2 = rot2 - rng.normal(0.0, np.sqrt(a1 * rot2**2 + a2 * trans**2), n)
    heading = th + r1
    return x + tr * np.cos(heading), y + tr * np.sin(heading), wrap(heading + r2)


def frames(rng, steps, k):
    """One frame of k (range, bearing) detections per step, from the true path."""
    lx, ly = landmarks(k)
    pose = (np.array([0.0]), np.array([-3.0]), np.array([0.0]))
    out = []
    for _ in range(steps):
        pose = sample_odometry(rng, *pose, CONTROL)
        x, y, th = (p[0] for p in pose)
        dx, dy = lx - x, ly - y
        r = np.hypot(dx, dy) + rng.normal(0.0, SIGMA_R, k)
        b = wrap(np.arctan2(dy, dx) - th + rng.normal(0.0, SIGMA_PHI, k))
        out.append((r, b))
    return out


def log_likelihood(x, y, th, frame, lx, ly):
    r, b = frame
    ll = np.zeros_like(x)
    for j in range(r.shape[0]):
        dx, dy = lx[j] - x, ly[j] - y
        er = (np.sqrt(dx * dx + dy * dy) - r[j]) / SIGMA_R
        eb = wrap(np.arctan2(dy, dx) - th - b[j]) / SIGMA_PHI
        ll -= 0.5 * (er * er + eb * eb)
    # The constant -ln(2 pi sigma_r sigma_phi) per detection cancels in the normalisation.
    return ll


def normalise(ll):
    m = ll.max()
    w = np.exp(ll - m)
    return w / w.sum()


def time_resample(rng, n, repeats):
    w = rng.random(n)
    w /= w.sum()
    x, y, th = rng.random(n), rng.random(n), rng.random(n)
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        idx = systematic_resample(w)
        x2, y2, th2 = x[idx], y[idx], th[idx]
        best = min(best, time.perf_counter() - t0)
    assert x2.shape == y2.shape == th2.shape == (n,)
    return best * 1e9 / n


def time_step(rng, n, steps, repeats, k=6):
    lx, ly = landmarks(k)
    zs = frames(rng, steps + 1, k)
    best = float("inf")
    for _ in range(repeats):
        x = rng.normal(0.0, 0.1, n)
        y = -3.0 + rng.normal(0.0, 0.1, n)
        th = rng.normal(0.0, 0.05, n)
        # One untimed step (NumPy's first calls allocate).
        x, y, th = sample_odometry(rng, x, y, th, CONTROL)
        t0 = time.perf_counter()
        for s in range(steps):
            x, y, th = sample_odometry(rng, x, y, th, CONTROL)
            w = normalise(log_likelihood(x, y, th, zs[s + 1], lx, ly))
            idx = systematic_resample(w)
            x, y, th = x[idx], y[idx], th[idx]
        best = min(best, time.perf_counter() - t0)
    return best * 1e9 / (n * steps)


def positive(s):
    """An argument that must be a positive integer (argparse names the flag on error)."""
    try:
        n = int(s)
    except ValueError:
        n = 0
    if n <= 0:
        raise argparse.ArgumentTypeError(f"`{s}` is not a positive integer")
    return n


def counts(s):
    """A comma-separated list of positive integers."""
    return [positive(x) for x in s.split(",")]


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--particles", type=counts, default=[1000, 100000, 1000000])
    p.add_argument("--steps", type=positive, default=5)
    p.add_argument("--repeats", type=positive, default=3)
    p.add_argument("--seed", type=int, default=1)
    a = p.parse_args()
    # filterpy draws its offset from numpy.random's global state.
    np.random.seed(a.seed)
    rng = np.random.default_rng(a.seed)
    runs = []
    for n in a.particles:
        runs.append(
            {
                "particles": n,
                "resample_ns": time_resample(rng, n, a.repeats),
                "step_ns": time_step(rng, n, a.steps, a.repeats),
            }
        )
    print(json.dumps({"runs": runs}))


if __name__ == "__main__":
    main()
