"""Seeded random parameter sets and input trajectories for the controller replays
(test_random_replays.py) and the plant (test_plant_fmu.py).

Every set is valid for the FMU's parameter checks (Hurwitz k1..k4 by Routh,
0 < alpha < 1, c1d != c2d, a1d >= 1, 0 < a2d < 1, ...). The controller
trajectories do not follow the model: theta_dot is a sinusoid unrelated to
theta plus random steps, so the observer error e is driven to where the
c1d sig(e)^a1d term balances the mismatch (|e| around 1) and, between
steps, decays through the region where c2d sig(e)^a2d dominates. The step
sizes vary from step to step (h_k in [0.5, 1.5] h0), so e' = (e_k - e_{k-1}) /
h_{k-1} is not the same as dividing by h_k.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

import reference as R

SEED = 20260915


def hurwitz_gains(rng) -> tuple[float, float, float, float]:
    """k1..k4 of (s^2 + 2 a s + a^2 + b^2)(s^2 + 2 c s + c^2 + d^2), a, c > 0."""
    a, c = rng.uniform(0.35, 1.4, 2)
    b, d = rng.uniform(0.0, 1.2, 2)
    p = np.polymul([1.0, 2 * a, a * a + b * b], [1.0, 2 * c, c * c + d * d])
    k4, k3, k2, k1 = (float(v) for v in p[1:])
    assert k4 * k3 > k2 and k4 * k3 * k2 > k2 * k2 + k4 * k4 * k1
    return k1, k2, k3, k4


def random_dobc_params(rng, discretization: int) -> R.ControllerParams:
    k1, k2, k3, k4 = hurwitz_gains(rng)
    c1d = float(rng.uniform(0.5, 4.0))
    c2d = float(rng.uniform(0.5, 4.0))
    while abs(c1d - c2d) < 0.3:
        c2d = float(rng.uniform(0.5, 4.0))
    return R.ControllerParams(
        law=R.LAW_DOBC, exponent_rule=int(rng.integers(1, 3)), discretization=discretization,
        M=float(rng.uniform(5.0, 50.0)), m=float(rng.uniform(1.0, 30.0)),
        l=float(rng.uniform(0.5, 4.0)), g=float(rng.uniform(9.0, 10.5)),
        kappa=float(rng.uniform(1.0, 6.0)), k1=k1, k2=k2, k3=k3, k4=k4,
        alpha=float(rng.uniform(0.6, 0.97)), rho_d=float(rng.uniform(0.005, 0.1)),
        k_d=float(rng.uniform(0.3, 3.0)), c1d=c1d, c2d=c2d,
        a1d=float(rng.uniform(1.5, 30.0)), a2d=float(rng.uniform(0.2, 0.9)))


def random_pfl_params(rng, law: int) -> R.ControllerParams:
    base = dict(law=law, M=float(rng.uniform(5.0, 50.0)), m=float(rng.uniform(1.0, 30.0)),
                l=float(rng.uniform(0.5, 4.0)), g=float(rng.uniform(9.0, 10.5)))
    if law == R.LAW_EDC:
        base.update(edc_kp=float(rng.uniform(0.1, 1.0)), edc_kd=float(rng.uniform(1.0, 5.0)),
                    edc_kE=float(rng.uniform(0.5, 3.0)),
                    edc_lambda=float(rng.uniform(0.5, 3.0)))
    else:
        base.update(pscdc_kp=float(rng.uniform(0.5, 3.0)),
                    pscdc_kd=float(rng.uniform(100.0, 2000.0)))
    return R.ControllerParams(**base)


def random_inputs(rng, n: int, h0: float = 1e-3, scale: float = 1.0, steps: float = 0.05):
    """(U, ts, hs): inputs U[k] = (x, x_dot, theta, theta_dot, p_d) at ts[k], step
    sizes hs[k]. `scale` scales every deviation from rest at p_d (so the law's
    mu, u and the model mismatch that keeps e up), `steps` the amplitude of the
    random theta_dot steps (each one jumps xi4, hence e, by about g * step)."""
    hs = h0 * rng.uniform(0.5, 1.5, n)
    ts = np.concatenate([[0.0], np.cumsum(hs)[:-1]])
    t = ts
    p_d = float(rng.uniform(-5.0, 5.0))

    def sinus(amp, wmin, wmax):
        return amp * np.sin(rng.uniform(wmin, wmax) * t + rng.uniform(0, 2 * math.pi))

    x = p_d + scale * (rng.uniform(-3.0, 3.0) + sinus(rng.uniform(0.5, 3.0), 0.2, 1.5))
    x_dot = scale * sinus(rng.uniform(0.1, 1.0), 0.2, 2.0)
    theta = scale * (sinus(rng.uniform(0.05, 0.4), 0.5, 3.0) + rng.uniform(-0.1, 0.1))
    theta_dot = scale * sinus(rng.uniform(0.15, 0.6), 1.0, 4.0)
    # random steps in theta_dot, about every 0.3 s
    level = np.zeros(n)
    k = 0
    while k < n:
        k += int(rng.integers(150, 450))
        level[k:] += steps * rng.uniform(-1.0, 1.0)
    theta_dot = theta_dot + level
    U = np.column_stack([x, x_dot, theta, theta_dot, np.full(n, p_d)])
    return U, ts, hs


def explicit_stiffness(p: R.ControllerParams, e: np.ndarray, hs: np.ndarray) -> float:
    """max_k h_k c1d a1d |e_k|^(a1d - 1): explicit Euler of the c1d term is
    stable while this stays below 2."""
    return float(np.max(hs * p.c1d * p.a1d * np.abs(e) ** (p.a1d - 1.0)))


def random_plant_params(rng) -> R.PlantParams:
    """A random crane with viscous and Coulomb friction (F_c > 0) and its smoothing
    velocity v_eps, a random initial state, profile, disturbance_hold and a
    disturbance_gain of either sign."""
    return R.PlantParams(
        M=float(rng.uniform(5.0, 50.0)), m=float(rng.uniform(1.0, 30.0)),
        l=float(rng.uniform(0.5, 4.0)), g=float(rng.uniform(9.0, 10.5)),
        x0=float(rng.uniform(-2.0, 2.0)), x_dot0=float(rng.uniform(-0.5, 0.5)),
        theta0=float(rng.uniform(-0.3, 0.3)), theta_dot0=float(rng.uniform(-0.3, 0.3)),
        disturbance=int(rng.integers(0, 4)), disturbance_hold=int(rng.integers(0, 2)),
        b_x=float(rng.uniform(0.0, 5.0)), F_c=float(rng.uniform(0.5, 8.0)),
        v_eps=float(np.exp(rng.uniform(np.log(0.002), np.log(0.05)))),
        disturbance_gain=float(rng.uniform(-2.0, 2.0)))


# the deliberate single-line bugs of issue 9 that a parameter change of the
# reference reproduces exactly (mutants 1-5), as {name: params -> params}
PARAM_MUTANTS = {
    "1 drop c1d term": lambda p: replace(p, c1d=0.0),
    "2 drop c2d term": lambda p: replace(p, c2d=0.0),
    "3 c1d for c2d": lambda p: replace(p, c2d=p.c1d),
    "4 swap a1d/a2d": lambda p: replace(p, a1d=p.a2d, a2d=p.a1d),
    "5 kappa +10%": lambda p: replace(p, kappa=1.1 * p.kappa),
    "5 k1 +10%": lambda p: replace(p, k1=1.1 * p.k1),
    "5 k2 +10%": lambda p: replace(p, k2=1.1 * p.k2),
    "5 k3 +10%": lambda p: replace(p, k3=1.1 * p.k3),
    "5 k4 +10%": lambda p: replace(p, k4=1.1 * p.k4),
}


def replay_reference_mutant_h(params, U, hs, antiwindup="full") -> np.ndarray:
    """Mutant 6 in the reference: e' (and, for discretization 2, the measured
    change of xi4) divided by this step's h instead of the previous one. Done
    from outside by setting the state's h_prev to h_k before each step."""
    c = R.Controller(params, antiwindup=antiwindup)
    out = np.zeros((len(U), 5))
    for k in range(len(U)):
        if not c.state.first:
            c.state.h_prev = float(hs[k])
        o = c.step(*(float(v) for v in U[k]), float(hs[k]))
        out[k] = (o.F, o.phi_d_hat, o.d_hat, o.w, o.e)
    return out
