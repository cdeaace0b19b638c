"""TEMPORARY: the step-wise EDMP interface (``edmp.stepper``) on today's core, until the core provides it.

Implements the contract the Drake systems are written against::

    stepper = edmp_stepper(edmp, dt, duration)
    x = stepper.initial_state(p0, q0, pg, qg); x = stepper.step(x, s, s_dot, pg, qg)
    out = stepper.output(x, s, pg, qg)      # StepOutput

Polar axis system only. Delete this module when ``EDMP.stepper`` lands.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from edmps_drake.math import quaternion as quat


@dataclass(frozen=True)
class StepOutput:
    position: np.ndarray
    quaternion: np.ndarray
    velocity: np.ndarray
    angular_velocity: np.ndarray
    acceleration: np.ndarray
    angular_acceleration: np.ndarray


def edmp_stepper(edmp, dt: float, duration: float | None = None):
    """``edmp.stepper(dt, duration)`` when the core has it, else the shim."""
    if hasattr(edmp, "stepper"):
        return edmp.stepper(dt, duration)
    return _ShimStepper(edmp, dt, duration)


def _cross(a, b):
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


class _ShimStepper:
    # State: y_p (3), ẏ_p (3), θ, θ̇, ρ, ρ̇, start position (3), start quaternion (4) = 17.
    n_state = 17

    def __init__(self, edmp, dt, duration=None):
        edmp._check_fitted()
        if edmp.axis_system != "polar":
            raise ValueError("the temporary stepper supports the polar axis system only")
        self._edmp = edmp
        self.tau = float(edmp.tau_ if duration is None else duration)
        self.dt = float(dt)
        self.alpha_s = float(edmp.alpha_s)
        self._sd_p = edmp.position_.spring_damper(self.tau, self.dt)
        self._sd_a = edmp.angle_.spring_damper(self.tau, self.dt)
        self._sd_r = edmp.axis_.radial_.spring_damper(self.tau, self.dt)
        self._R_ref = quat.to_rotation_matrix(edmp.reference_quaternion_)

    def _time(self, s):
        return -self.tau / self.alpha_s * np.log(max(s, 1e-300))

    def _memo(self, key, make):
        memo = self.__dict__.setdefault("_memo_table", {})
        if key not in memo:
            if len(memo) > 64:
                memo.clear()
            memo[key] = make()
        return memo[key]

    def _goal(self, qg):
        qg = np.asarray(qg, float)
        def make():
            theta, axis = self._edmp.decompose(qg[None], "goal")
            return float(theta[0]), axis[0]
        return self._memo(("g", qg.tobytes()), make)

    def _start(self, x):
        q0 = np.array(x[13:17])
        def make():
            theta, axis = self._edmp.decompose(q0[None], "start")
            return float(theta[0]), axis[0]
        return self._memo(("s", q0.tobytes()), make)

    def _frame(self, axis0, axis_g):
        return self._memo(("f", axis0.tobytes(), axis_g.tobytes()),
                          lambda: self._edmp.axis_.frame(axis0[None], axis_g[None], self.tau))

    def initial_state(self, p0, q0, pg, qg):
        e = self._edmp
        x = np.zeros(self.n_state)
        x[13:17] = np.asarray(q0, float) / np.linalg.norm(q0)
        x[10:13] = p0
        theta0, axis0 = self._start(x)
        theta_g, axis_g = self._goal(qg)
        x[0:3] = p0
        x[3:6] = e.position_.start_velocity(np.asarray(p0, float)[None], np.asarray(pg, float)[None], self.tau)[0]
        x[6] = theta0
        x[7] = e.angle_.start_velocity(np.array([[theta0]]), np.array([[theta_g]]), self.tau)[0, 0]
        rho0 = e.axis_.frame(axis0[None], axis_g[None], self.tau)[0][0]
        x[8] = rho0
        x[9] = e.axis_.radial_.start_velocity(np.array([[rho0]]), np.zeros((1, 1)), self.tau)[0, 0]
        return x

    def step(self, x, phase, phase_rate, pg, qg):
        e = self._edmp
        s_mid = phase * np.exp(phase_rate / phase * self.dt / 2.0)
        t_mid = np.array(self._time(s_mid))
        p0 = x[10:13]
        theta0, axis0 = self._start(x)
        theta_g, axis_g = self._goal(qg)
        rho0 = self._frame(axis0, axis_g)[0][0]
        pg = np.asarray(pg, float)
        y = x.copy()
        u = e.position_.forcing(t_mid, p0, pg, self.tau)
        z = self._sd_p.step(np.column_stack([x[0:3] - pg, x[3:6]]), u)
        y[0:3], y[3:6] = z[:, 0] + pg, z[:, 1]
        u = e.angle_.forcing(t_mid, np.array([theta0]), np.array([theta_g]), self.tau)
        z = self._sd_a.step(np.array([[x[6] - theta_g, x[7]]]), u)
        y[6], y[7] = z[0, 0] + theta_g, z[0, 1]
        u = e.axis_.radial_.forcing(t_mid, np.array([rho0]), np.zeros(1), self.tau)
        z = self._sd_r.step(np.array([[x[8], x[9]]]), u)
        y[8], y[9] = z[0, 0], z[0, 1]
        return y

    def output(self, x, phase, pg, qg):
        from edmps_drake.systems.pose_assembler import angular_acceleration, angular_velocity
        from edmps_drake.systems.axis_transformation_system import _PolarStepper
        e = self._edmp
        t = self._time(phase)
        theta0, axis0 = self._start(x)
        theta_g, axis_g = self._goal(qg)
        pg = np.asarray(pg, float)
        sp = e.position_.spring_damper
        k_p, d_p = e.position_.alpha * e.position_.beta_, e.position_.alpha * self.tau
        u = e.position_.forcing(np.array(t), x[10:13], pg, self.tau)
        acc = (u - k_p * (x[0:3] - pg) - d_p * x[3:6]) / self.tau**2
        k_a, d_a = e.angle_.alpha * e.angle_.beta_, e.angle_.alpha * self.tau
        u = e.angle_.forcing(np.array(t), np.array([theta0]), np.array([theta_g]), self.tau)[0]
        theta_dd = (u - k_a * (x[6] - theta_g) - d_a * x[7]) / self.tau**2
        polar = _PolarStepper.__new__(_PolarStepper)
        polar._axis, polar.goal, polar.tau, polar.dt = e.axis_, axis_g, self.tau, self.dt
        polar.frame = self._frame(axis0, axis_g)
        radial = e.axis_.radial_
        k_r, d_r = radial.alpha * radial.beta_, radial.alpha * self.tau
        u = radial.forcing(np.array(t), np.array([polar.frame[0][0]]), np.zeros(1), self.tau)[0]
        rho_dd = (u - k_r * x[8] - d_r * x[9]) / self.tau**2

        class _Radial:
            @staticmethod
            def acceleration(_x, _k):
                return np.array([rho_dd])
        polar._radial = _Radial
        v = e.axis_.axis_at(np.array([x[8]]), t, self.tau, axis_g[None], polar.frame)[0]
        v = v / np.linalg.norm(v)
        polar.dt = 1.0
        v_d, v_dd = polar.derivatives(x[8:10], t)
        omega = angular_velocity(x[6], x[7], v, v_d)
        alpha = angular_acceleration(x[6], x[7], theta_dd, v, v_d, v_dd)
        q = quat.multiply(e.reference_quaternion_, quat.from_angle_axis(np.array([x[6]]), v[None])[0])
        return StepOutput(x[0:3].copy(), q, x[3:6].copy(), self._R_ref @ omega, acc, self._R_ref @ alpha)
