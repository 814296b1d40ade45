"""An independent crane plant as a pythonfmu FMU (built by the interop tests).

Written from the equations of the 2-D overhead crane (docs/controller.md section 1),
not from the Rust plant:

    (M + m sin^2 th) x'' = F + d + m sin th (g cos th + l th'^2)
    th'' = -(x'' cos th + g sin th) / l

with the G1 disturbance d(t) = 5 sin(0.4 pi t) for t <= 20 s, 0 after
(``disturbance`` = 1; 0 = none). ``disturbance_hold`` = 1 samples d at the
start of each communication step and holds it over the step (0: d(t)
evaluated continuously). Each doStep integrates [t, t + h] with F held, by
classic RK4 with ``n_sub`` equal substeps (default 8: 0.125 ms substeps at
h = 1 ms, a local error far below 1e-12). The state starts at rest at x = 0,
theta = 0.

Parameter names and default values are the CranePlant FMU's (read from its
modelDescription XML); outputs (names as the CranePlant FMU's): x, x_dot, theta, theta_dot, d (the
disturbance acting at the current time), phi_d = -d cos th / ((M + m sin^2 th) l).
"""

import math

from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Integer, Real

# the CranePlant FMU's defaults, from its XML (pyplant.build copies model_defaults.py and
# CranePlant.xml into this FMU's resources, next to this script)
from model_defaults import PLANT, defaults

_TWO_PI_FIFTH = 0.4 * math.pi


# the parameters this plant shares with CranePlant (defaults from CranePlant.xml)
SHARED_PARAMETERS = ("M", "m", "l", "g", "disturbance", "disturbance_hold")


class PyCranePlant(Fmi2Slave):

    author = "crane-dobc-fmu interop tests"
    description = ("Independent 2-D overhead crane plant (pythonfmu) with the G1 disturbance, "
                   "RK4 with n_sub substeps per communication step")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        # input
        self.F = 0.0
        # parameters: the names and defaults of the CranePlant FMU's, n_sub its own
        for name, value in defaults(PLANT, SHARED_PARAMETERS).items():
            setattr(self, name, value)
        self.n_sub = 8
        # state / outputs
        self.x = 0.0
        self.x_dot = 0.0
        self.theta = 0.0
        self.theta_dot = 0.0
        self.d = 0.0
        self.phi_d = 0.0

        self.register_variable(Real("F", causality=Fmi2Causality.input,
                                    variability=Fmi2Variability.continuous,
                                    description="Force on the trolley (N), held over each step"))
        for name, what in (("M", "trolley mass (kg)"), ("m", "payload mass (kg)"),
                           ("l", "cable length (m)"), ("g", "gravity (m/s2)")):
            self.register_variable(Real(name, causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.fixed, description=what))
        self.register_variable(Integer("disturbance", causality=Fmi2Causality.parameter,
                                       variability=Fmi2Variability.fixed,
                                       description="0 none, 1 G1 = 5 sin(0.4 pi t) for t <= 20"))
        self.register_variable(Integer("disturbance_hold", causality=Fmi2Causality.parameter,
                                       variability=Fmi2Variability.fixed,
                                       description="1: d sampled at each step start and held"))
        self.register_variable(Integer("n_sub", causality=Fmi2Causality.parameter,
                                       variability=Fmi2Variability.fixed,
                                       description="RK4 substeps per communication step"))
        for name, what in (("x", "trolley position (m)"), ("x_dot", "trolley velocity (m/s)"),
                           ("theta", "swing angle (rad)"), ("theta_dot", "swing rate (rad/s)"),
                           ("d", "disturbance acting now (N)"),
                           ("phi_d", "-d cos(theta) / ((M + m sin^2 theta) l) (1/s2)")):
            self.register_variable(Real(name, causality=Fmi2Causality.output,
                                        variability=Fmi2Variability.continuous,
                                        initial=Fmi2Initial.exact, description=what))

    # -- model ---------------------------------------------------------------
    def _dist(self, t):
        if self.disturbance == 0:
            return 0.0
        if self.disturbance == 1:
            return 5.0 * math.sin(_TWO_PI_FIFTH * t) if t <= 20.0 else 0.0
        raise ValueError(f"disturbance = {self.disturbance} is not 0 or 1")

    def _outputs(self, t):
        self.d = self._dist(t)
        s, c = math.sin(self.theta), math.cos(self.theta)
        self.phi_d = -self.d * c / ((self.M + self.m * s * s) * self.l)

    def exit_initialization_mode(self):
        if self.disturbance_hold not in (0, 1):
            raise ValueError(f"disturbance_hold = {self.disturbance_hold} is not 0 or 1")
        if self.n_sub < 1:
            raise ValueError(f"n_sub = {self.n_sub} must be >= 1")
        self._t = 0.0
        self._outputs(0.0)

    def setup_experiment(self, start_time, stop_time, tolerance):
        self._t = start_time

    def do_step(self, current_time, step_size):
        M, m, l, g, F = self.M, self.m, self.l, self.g, self.F
        sin, cos = math.sin, math.cos
        hold = self.disturbance_hold == 1
        d_held = self._dist(current_time)
        dist = self._dist

        def acc(t, th, w):
            s, c = sin(th), cos(th)
            d = d_held if hold else dist(t)
            xdd = (F + d + m * s * (g * c + l * w * w)) / (M + m * s * s)
            return xdd, -(xdd * c + g * s) / l

        x, v, th, w = self.x, self.x_dot, self.theta, self.theta_dot
        n = int(self.n_sub)
        dt = step_size / n
        for i in range(n):
            t = current_time + i * dt
            a1, b1 = acc(t, th, w)
            v2, th2, w2 = v + 0.5 * dt * a1, th + 0.5 * dt * w, w + 0.5 * dt * b1
            a2, b2 = acc(t + 0.5 * dt, th2, w2)
            v3, th3, w3 = v + 0.5 * dt * a2, th + 0.5 * dt * w2, w + 0.5 * dt * b2
            a3, b3 = acc(t + 0.5 * dt, th3, w3)
            v4, th4, w4 = v + dt * a3, th + dt * w3, w + dt * b3
            a4, b4 = acc(t + dt, th4, w4)
            x += dt / 6.0 * (v + 2.0 * v2 + 2.0 * v3 + v4)
            v += dt / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
            th += dt / 6.0 * (w + 2.0 * w2 + 2.0 * w3 + w4)
            w += dt / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
        self.x, self.x_dot, self.theta, self.theta_dot = x, v, th, w
        self._t = current_time + step_size
        self._outputs(self._t)
        return True
