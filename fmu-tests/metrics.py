"""The section-7 metrics of the paper, computed from a recorded run.

A record is a dict of equally long numpy arrays (see ``reference.SIGNALS``):
row k holds the plant outputs at t_k and the controller outputs computed at
t_k from them (F_k, phi_d_hat_k; the estimate used for F_k).
"""

from __future__ import annotations

import math

import numpy as np

BAND = 0.02     # the tables' rise-time band (m)
T_RES = 10.0    # theta_res / e_max are taken for t >= 10 s

METRIC_NAMES = ("tr", "tr_strict", "theta_max", "theta_res", "e_max", "F_max",
                "phi_err_max")


def _first_time(t, mask):
    idx = np.flatnonzero(mask)
    return float(t[idx[0]]) if idx.size else math.nan


def metrics(rec: dict, p_d: float, band: float = BAND, t_res: float = T_RES,
            t_from_phi: float = 0.0) -> dict:
    """tr (first t with x >= p_d - band), tr_strict (x >= p_d), theta_max (deg),
    theta_res (deg, t >= t_res), e_max (m, t >= t_res), F_max (N),
    phi_err_max (max |phi_d_hat - phi_d| for t >= t_from_phi, rows where
    both are finite)."""
    t = np.asarray(rec["t"])
    x = np.asarray(rec["x"])
    th = np.asarray(rec["theta"])
    F = np.asarray(rec["F"])
    late = t >= t_res - 1e-9
    perr = np.abs(np.asarray(rec["phi_d_hat"]) - np.asarray(rec["phi_d"]))
    psel = (t >= t_from_phi - 1e-9) & np.isfinite(perr)
    return {
        "tr": _first_time(t, x >= p_d - band),
        "tr_strict": _first_time(t, x >= p_d),
        "theta_max": float(np.degrees(np.max(np.abs(th)))),
        "theta_res": float(np.degrees(np.max(np.abs(th[late])))) if late.any() else math.nan,
        "e_max": float(np.max(np.abs(x[late] - p_d))) if late.any() else math.nan,
        "F_max": float(np.nanmax(np.abs(F))),
        "phi_err_max": float(np.max(perr[psel])) if psel.any() else math.nan,
    }


def format_metrics(m: dict) -> str:
    return (f"tr {m['tr']:.3f}  tr_strict {m['tr_strict']:.3f}  "
            f"theta_max {m['theta_max']:.3f}  theta_res {m['theta_res']:.4f}  "
            f"e_max {m['e_max']:.4f}  F_max {m['F_max']:.2f}  "
            f"phi_err_max {m['phi_err_max']:.5f}")
