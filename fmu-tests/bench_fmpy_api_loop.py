"""The G1 closed loop written with FMPy FMU2Slave's own API (getReal/setReal/doStep), as an
FMPy user writes it, timed for scripts/bench.sh. cosim.py calls the same C functions through raw
ctypes with preallocated arrays, which is faster; the benchmark reports both. The forces must
equal cosim.py's bit for bit, so both loops do the same work.

Usage: python bench_fmpy_api_loop.py FMU_DIR   (prints the median loop time in ms)
"""
import statistics, sys, time
from pathlib import Path
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
import cosim
d = Path(sys.argv[1])
def load(path, name):
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    return fmu, vr
times = []
for _ in range(5):
    c, cv = load(d / "CraneController.fmu", "controller")
    p, pv = load(d / "CranePlant.fmu", "plant")
    c.setInteger([cv["exponent_rule"]], [2]); c.setReal([cv["m"], cv["p_d"]], [12.0, 15.0])
    p.setInteger([pv["disturbance"], pv["disturbance_hold"]], [1, 1]); p.setReal([pv["m"]], [12.0])
    c.exitInitializationMode(); p.exitInitializationMode()
    meas = [pv[n] for n in ("x", "x_dot", "theta", "theta_dot")]
    cin = [cv[n] for n in ("x", "x_dot", "theta", "theta_dot")]
    cout = [cv[n] for n in ("F", "phi_d_hat", "d_hat")]
    pf = [pv["F"]]
    h, F = 1e-3, []
    t0 = time.perf_counter()
    for k in range(20000):
        t = k * h
        c.setReal(cin, p.getReal(meas))
        c.doStep(t, h)
        u = c.getReal(cout)
        p.setReal(pf, u[:1])
        p.doStep(t, h)
        F.append(u[0])
    times.append(time.perf_counter() - t0)
    for f in (c, p):
        f.terminate(); f.freeInstance()
ref, _ = cosim.run_scenario("G1", 1, 2, h=1e-3, t_end=20.0, disturbance_hold=1,
                            controller_fmu=d / "CraneController.fmu", plant_fmu=d / "CranePlant.fmu")
assert list(ref["F"][:20000]) == F, "the API loop must give the same forces as cosim.py"
print(f"{statistics.median(times) * 1e3:.3f}")
