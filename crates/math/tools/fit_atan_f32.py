#!/usr/bin/env python3
"""The coefficients of `atan2_f32`'s polynomial (crates/math/src/trig32.rs, `U`).

atan t = t + t*z*u(z), z = t^2, 0 <= t <= 1, u of degree 7: a least-squares fit of
(atan(sqrt z)/sqrt z - 1)/z on 4000 Chebyshev nodes of [0, 1], weighted by t*z/atan(t) (the
error in units of the result), with Lawson's reweighting (60 rounds) towards the minimax fit.
Prints the largest weighted error in units of 2^-24 (relative to atan t) and the coefficients
rounded to f32 with their bit patterns. Needs numpy (not a dependency of the project: run by hand).
"""
import numpy as np


def fit(deg, iters=60, nodes=4000):
    k = np.arange(nodes)
    z = (1 - np.cos(np.pi * (k + 0.5) / nodes)) / 2
    t = np.sqrt(z)
    target = (np.arctan(t) / t - 1) / z
    wgt = t * z / np.arctan(t)
    a = np.vander(z, deg + 1, increasing=True)
    w = np.ones(nodes)
    for _ in range(iters):
        c, *_ = np.linalg.lstsq(a * (wgt * w)[:, None], target * wgt * w, rcond=None)
        err = np.abs((a @ c - target) * wgt)
        w = w * np.sqrt(err / err.max() + 1e-3)
        w /= w.max()
    return c, err.max()


if __name__ == "__main__":
    c, e = fit(7)
    print(f"max weighted error: {e / 2**-24:.3f} x 2^-24")
    for v in c:
        f = np.float32(v)
        print(f"{float(f):.9g}  0x{np.array(f).view(np.uint32):08X}")
