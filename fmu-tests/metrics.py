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
THETA_BAND_DEG = 0.5  # the swing band of the settling time (deg)

METRIC_NAMES = ("tr", "tr_strict", "theta_max", "theta_res", "e_max", "F_max",
                "phi_err_max", "ts")


def _first_time(t, mask):
    idx = np.flatnonzero(mask)
    return float(t[idx[0]]) if idx.size else math.nan


def _settled_from(t, inside):
    """The first time from which `inside` holds at every later sample (nan if the last sample
    is outside)."""
    if inside.size == 0 or not inside[-1]:
        return math.nan
    outside = np.flatnonzero(~inside)
    return float(t[outside[-1] + 1]) if outside.size else float(t[0])


def metrics(rec: dict, p_d: float, band: float = BAND, t_res: float = T_RES,
            t_from_phi: float = 0.0) -> dict:
    """The metrics of the move from x0 = x[0] to p_d, either direction:
    tr (first t with |x - p_d| < band; t[0] for a move shorter than the band),
    tr_strict (first t with x at or past p_d seen from x0: (x - p_d) has the sign of
    (p_d - x0) or is 0; t[0] if x0 = p_d), theta_max (deg), theta_res (deg, t >= t_res),
    e_max (m, t >= t_res), F_max (N), phi_err_max (max |phi_d_hat - phi_d| for
    t >= t_from_phi, rows where both are finite), ts (the first t from which
    |x - p_d| < band and |theta| < 0.5 deg hold to the end) and short_move
    (|p_d - x0| < band); nan where never reached."""
    t = np.asarray(rec["t"])
    x = np.asarray(rec["x"])
    th = np.asarray(rec["theta"])
    F = np.asarray(rec["F"])
    late = t >= t_res - 1e-9
    perr = np.abs(np.asarray(rec["phi_d_hat"]) - np.asarray(rec["phi_d"]))
    psel = (t >= t_from_phi - 1e-9) & np.isfinite(perr)
    err = x - p_d
    move = p_d - x[0]
    near = np.abs(err) < band
    return {
        "tr": _first_time(t, near),
        "tr_strict": _first_time(t, np.sign(err) * np.sign(move) >= 0.0 if move != 0.0
                                 else np.ones_like(x, bool)),
        "theta_max": float(np.degrees(np.max(np.abs(th)))),
        "theta_res": float(np.degrees(np.max(np.abs(th[late])))) if late.any() else math.nan,
        "e_max": float(np.max(np.abs(err[late]))) if late.any() else math.nan,
        "F_max": float(np.nanmax(np.abs(F))),
        "phi_err_max": float(np.max(perr[psel])) if psel.any() else math.nan,
        "ts": _settled_from(t, near & (np.abs(th) < THETA_BAND_DEG * math.pi / 180.0)),
        "short_move": bool(abs(move) < band),
    }


def format_metrics(m: dict) -> str:
    return (f"tr {m['tr']:.3f}  tr_strict {m['tr_strict']:.3f}  "
            f"theta_max {m['theta_max']:.3f}  theta_res {m['theta_res']:.4f}  "
            f"e_max {m['e_max']:.4f}  F_max {m['F_max']:.2f}  "
            f"phi_err_max {m['phi_err_max']:.5f}")


# ---------------------------------------------------------------------------
# reference tables (controller.md section 7)
# ---------------------------------------------------------------------------

TABLE_COLS = ("tr", "theta_max", "theta_res", "e_max", "F_max", "phi_err_max")


def _cells(rows: dict) -> dict:
    """{row: {metric: value}} of a table written as {row: values in TABLE_COLS order}."""
    return {name: dict(zip(TABLE_COLS, values, strict=True)) for name, values in rows.items()}


# "equations" rows at h = 1 ms, DOBC with exponent_rule = published. All cells,
# G2.2's included, are reproduced with the plant's disturbance_hold = 1 (d(t_k)
# held over each step); with d(t) continuous G2.2 gives theta_res 0.2222 and
# phi_err_max 0.22548 (outside SPEC_TOL_PHI_G22; PIN_G22_CONTINUOUS).
SPEC_EQUATIONS = _cells({
    #        tr     theta_max theta_res e_max  F_max  phi_err_max
    "G1":   (8.67,  15.06,    0.383,    0.036, 70.48, 0.0028),
    "G2.1": (10.79, 10.17,    0.104,    0.029, 51.45, 0.0027),
    "G2.2": (10.87, 10.17,    0.218,    0.030, 56.01, 0.2234),
})
SPEC_TOL = dict(tr=0.03, theta_max=0.03, theta_res=0.01, e_max=0.003, F_max=0.2,
                phi_err_max=0.0005)
SPEC_TOL_PHI_G22 = 0.002

# the plant's disturbance_hold
HELD, CONTINUOUS = 1, 0

# The SPEC_EQUATIONS cells checked as stated, as (hold, scenario, metric): with d
# held every cell, with d continuous every cell but G2.2 phi_err_max (which the
# tests compare with the held run instead).
EQUATIONS_CELLS = [
    (hold, sc, m)
    for hold in (HELD, CONTINUOUS)
    for sc in ("G1", "G2.1", "G2.2")
    for m in TABLE_COLS
    if (hold, sc, m) != (CONTINUOUS, "G2.2", "phi_err_max")
]

# published Table 1 (None: no value in the paper)
PAPER_TABLE1 = _cells({
    #            tr     theta_max theta_res e_max F_max  phi_err_max
    "G1":       (8.67,  15.05,    0.38,     0.04, 70.43, 0.005),
    "G2.1":     (10.80, 10.16,    0.11,     0.0,  51.44, 0.004),
    "G2.2":     (10.90, 10.16,    0.21,     0.0,  56.05, 0.222),
    "EDC G1":   (8.13,  15.61,    1.31,     0.11, 112.5, None),
    "PSCDC G1": (15.86, 7.31,     2.12,     0.17, 43.2,  None),
})

# other section-7 statements checked by the tests: (value, tolerance)
SPEC_EDC_G1 = dict(tr=(8.2, 0.2), F_max=(108.0, 1.0))
SPEC_PSCDC_G1 = dict(tr=(16.0, 0.2), F_max=(43.2, 1.0))

# Regression pins, not the spec: values this project's implementation printed (the
# reference loop and the FMUs agree on them), kept so that a change of the results shows.
# The spec and the paper give no number for them. (value, tolerance)
# G1 with the theory rule (eq. 42), section-5 discretization, d held:
PIN_THEORY_G1 = dict(tr_strict=(17.31, 0.05), theta_max=(10.11, 0.05), F_max=(44.7, 0.3))
# G2.2 with d continuous (disturbance_hold = 0), published rule: the two cells that leave
# the paper's / spec's bounds (held: theta_res 0.2179, phi_err_max 0.22444)
PIN_G22_CONTINUOUS = dict(theta_res=(0.2222, 0.001), phi_err_max=(0.22548, 0.0002))

# tables printed by conftest.pytest_terminal_summary
REPORT: dict[str, list[str]] = {}

_FMT = dict(tr="{:8.3f}", tr_strict="{:9.3f}", theta_max="{:9.3f}", theta_res="{:9.4f}",
            e_max="{:7.4f}", F_max="{:8.2f}", phi_err_max="{:11.5f}")


def table_header(cols=TABLE_COLS, label_width=26) -> str:
    widths = [len(_FMT[c].format(0.0)) for c in cols]
    return "".join([f"{'row':<{label_width}}"] + [f"{c:>{w + 1}}" for c, w in zip(cols, widths)])


def table_row(label: str, m: dict, cols=TABLE_COLS, label_width=26) -> str:
    parts = [f"{label:<{label_width}}"]
    for c in cols:
        v = m.get(c)
        w = len(_FMT[c].format(0.0))
        if v is None or (isinstance(v, float) and math.isnan(v)):
            parts.append(f"{'-':>{w + 1}}")
        else:
            parts.append(" " + _FMT[c].format(v))
    return "".join(parts)


def diff_row(label: str, ours: dict, ref: dict, cols=TABLE_COLS, label_width=26) -> str:
    d = {}
    for c in cols:
        a, b = ours.get(c), ref.get(c)
        d[c] = None if a is None or b is None else a - b
    return table_row(label, d, cols, label_width)
