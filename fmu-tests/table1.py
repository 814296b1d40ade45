#!/usr/bin/env python3
"""Reproduce the paper's Table 1 (simulation part) with the FMUs through FMPy.

    python fmu-tests/table1.py [--out DIR] [--h 0.001] [--hold {0,1}] [--discretization {1,2}]
                               [--reference]

Runs G1, G2.1, G2.2 with DOBC (exponent_rule 2 = published and 1 = theory)
and EDC, PSCDC on G1 (Gauss-Seidel co-simulation of target/fmu/CraneController.fmu
and target/fmu/CranePlant.fmu), prints the paper's Table 1 next to ours with
the difference, and writes one CSV per run (t, x, x_dot, theta, theta_dot, F,
phi_d_hat, phi_d, d, d_hat) into DIR (default: <repo>/out/table1).

--hold sets the plant's disturbance_hold for the table (default 1: d sampled
at the start of each step and held over it, like a Simulink discrete source;
it is what reproduces the paper's G2.2 row and the spec's "equations" rows).
Below the table the DOBC rows are printed again with the other setting
(by default: d continuous in time, the plant FMU's default) for comparison;
their CSVs get the suffix _hold0 / _hold1.
--discretization sets the controller's discretization (default 1, explicit:
the section-5 algorithm, which reproduces every Table 1 cell; 2, the FMU's
default, gives G2.1 / G2.2 F_max 0.085 / 0.094 N below the paper's, outside
its rounding, and a smaller phi_err_max without the sign chatter).
--reference uses the pure-Python reference loop instead of the FMUs.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import reference as R  # noqa: E402
from metrics import (PAPER_TABLE1, SPEC_EQUATIONS, diff_row, metrics, table_header,  # noqa: E402
                     table_row)

RUNS = [
    # (label, csv name, scenario, law, rule, paper row)
    ("DOBC published G1", "G1_dobc_published", "G1", 1, 2, "G1"),
    ("DOBC published G2.1", "G2.1_dobc_published", "G2.1", 1, 2, "G2.1"),
    ("DOBC published G2.2", "G2.2_dobc_published", "G2.2", 1, 2, "G2.2"),
    ("DOBC theory G1", "G1_dobc_theory", "G1", 1, 1, None),
    ("DOBC theory G2.1", "G2.1_dobc_theory", "G2.1", 1, 1, None),
    ("DOBC theory G2.2", "G2.2_dobc_theory", "G2.2", 1, 1, None),
    ("EDC G1", "G1_edc", "G1", 2, 2, "EDC G1"),
    ("PSCDC G1", "G1_pscdc", "G1", 3, 2, "PSCDC G1"),
]

HOLD_TEXT = {
    1: "d sampled at the start of each step and held over it (like a Simulink discrete "
       "source); this is what reproduces the paper's G2.2 row and the spec's rows",
    0: "d(t) continuous in time (the plant FMU's default)",
}

COLS = ("tr", "tr_strict", "theta_max", "theta_res", "e_max", "F_max", "phi_err_max")
W = 24


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=HERE.parent / "out" / "table1",
                    help="directory for the CSV trajectories (default: out/table1)")
    ap.add_argument("--h", type=float, default=1e-3, help="communication step (s)")
    ap.add_argument("--t-end", type=float, default=20.0, help="stop time (s)")
    ap.add_argument("--hold", type=int, choices=(0, 1), default=1,
                    help="plant disturbance_hold for the table: 1 = d(t_k) held over each "
                         "step (default, reproduces the paper), 0 = d(t) continuous")
    ap.add_argument("--discretization", type=int, choices=(1, 2), default=1,
                    help="controller discretization: 1 = explicit, section 5 (default, "
                         "reproduces Table 1), 2 = implicit consistent (the FMU default)")
    ap.add_argument("--reference", action="store_true",
                    help="use the pure-Python reference loop instead of the FMUs")
    ap.add_argument("--controller-fmu", type=Path, default=None)
    ap.add_argument("--plant-fmu", type=Path, default=None)
    args = ap.parse_args(argv)

    import cosim

    if not args.reference:
        for p in (args.controller_fmu or cosim.CONTROLLER_FMU, args.plant_fmu or cosim.PLANT_FMU):
            if not Path(p).is_file():
                print(f"error: {p} is missing; build the FMUs with `cargo build --release` "
                      f"or use --reference", file=sys.stderr)
                return 2
    args.out.mkdir(parents=True, exist_ok=True)

    src = "pure-Python reference" if args.reference else "FMUs via FMPy (Gauss-Seidel)"

    def simulate(sc, law, rule, hold):
        t0 = time.perf_counter()
        if args.reference:
            rec, p_d = cosim.reference_scenario(sc, law, rule, h=args.h, t_end=args.t_end,
                                                disturbance_hold=hold,
                                                discretization=args.discretization)
        else:
            rec, p_d = cosim.run_scenario(sc, law, rule, h=args.h, t_end=args.t_end,
                                          disturbance_hold=hold,
                                          discretization=args.discretization,
                                          controller_fmu=args.controller_fmu,
                                          plant_fmu=args.plant_fmu)
        return rec, p_d, metrics(rec, p_d), time.perf_counter() - t0

    print(f"Table 1 (simulation), {src}, h = {args.h:g} s, t_end = {args.t_end:g} s")
    print(f"disturbance_hold = {args.hold}: {HOLD_TEXT[args.hold]}")
    print(f"controller discretization = {args.discretization} "
          f"({'explicit, section 5' if args.discretization == 1 else 'implicit consistent'})")
    print("tr: first t with x >= p_d - 0.02 m; tr_strict: x >= p_d; theta_res, e_max: t >= 10 s;")
    print("phi_err_max: max |phi_d_hat - phi_d| (estimate used at t_k vs plant at t_k)\n")
    print(table_header(COLS, W))
    main_metrics = {}
    for label, csv, sc, law, rule, paper in RUNS:
        rec, p_d, m, dt = simulate(sc, law, rule, args.hold)
        main_metrics[label] = m
        cosim.write_csv(rec, args.out / f"{csv}.csv")
        print(table_row(f"{label}", m, COLS, W) + f"   ({dt:.2f} s)")
        if paper is not None:
            print(table_row("  paper", PAPER_TABLE1[paper], COLS, W))
            print(diff_row("  ours - paper", m, PAPER_TABLE1[paper], COLS, W))
        if paper in SPEC_EQUATIONS and abs(args.h - 1e-3) < 1e-15:
            print(table_row("  spec 'equations'", SPEC_EQUATIONS[paper], COLS, W))
            print(diff_row("  ours - spec", m, SPEC_EQUATIONS[paper], COLS, W))

    other = 1 - args.hold
    print(f"\nFor comparison, the DOBC rows with disturbance_hold = {other}: {HOLD_TEXT[other]}")
    print(table_header(COLS, W))
    for label, csv, sc, law, rule, paper in RUNS:
        if law != 1:
            continue
        rec, p_d, m, dt = simulate(sc, law, rule, other)
        cosim.write_csv(rec, args.out / f"{csv}_hold{other}.csv")
        print(table_row(f"{label}", m, COLS, W) + f"   ({dt:.2f} s)")
        print(diff_row(f"  hold {other} - hold {args.hold}", m, main_metrics[label], COLS, W))
        if paper is not None:
            print(diff_row("  ours - paper", m, PAPER_TABLE1[paper], COLS, W))
    print(f"\ntrajectories: {args.out}/*.csv")
    print("Note: the paper's e_max '0' for G2 is inconsistent with its G1 definition "
          "(controller.md section 7); EDC/PSCDC are reconstructions (section 6).")
    return 0


if __name__ == "__main__":
    sys.exit(main())
