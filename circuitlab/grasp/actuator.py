"""The finger force loop: python-control for the linear part, a fixed step for the rest.

The linear closed-loop response (``1/(τs + 1)`` or a second-order pair) is built with
``control.tf`` and discretised exactly with ``control.sample_system(..., method="zoh")``, then
stepped by hand over the batch with the saturation to ``[0, F_max]``; why not
``control.forced_response``: docs/grasp.md, "The model" (finger force loop).
"""

from __future__ import annotations

import math

import numpy as np

from circuitlab.data_classes import dataclass
from circuitlab.grasp.parameters import ActuatorModel

__all__ = ["DiscreteActuator", "discretize_actuator", "step_response_closed_form"]


@dataclass(frozen=True)
class DiscreteActuator:
    """Discrete state-space model ``x[k+1] = A x[k] + B u[k]``, ``y[k] = C x[k] + D u[k]``.

    Attributes
    ----------
    a, b, c, d
        Matrices of shapes ``(n, n)``, ``(n, 1)``, ``(1, n)``, ``(1, 1)``.
    dt
        Step, s.
    max_force_n
        Saturation of the command.
    """

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    d: np.ndarray
    dt: float
    max_force_n: float

    @property
    def order(self) -> int:
        """Number of states."""
        return int(self.a.shape[0])

    def steady_state(self, force: np.ndarray) -> np.ndarray:
        """States ``(n_batch, n)`` at rest with output ``force`` (unit DC gain)."""
        force = np.asarray(force, dtype=float)
        # x = (I - A)^-1 B u at rest
        x_unit = np.linalg.solve(np.eye(self.order) - self.a, self.b[:, 0])
        return force[:, None] * x_unit[None, :]

    def step(self, state: np.ndarray, command: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Advance ``(n_batch, n)`` states one step under ``(n_batch,)`` force references, N, ``command``
        (clipped to ``[0, max_force_n]``); returns the next states and the force at the *current* step."""
        u = np.clip(command, 0.0, self.max_force_n)
        force = state @ self.c[0] + self.d[0, 0] * u
        new_state = state @ self.a.T + u[:, None] * self.b[:, 0][None, :]
        return new_state, force

    def simulate(self, command: np.ndarray, initial_force: float = 0.0) -> np.ndarray:
        """Force response, N, of one trial to ``(n_steps,)`` references ``command`` held over each step,
        from rest at ``initial_force``."""
        command = np.asarray(command, dtype=float)
        state = self.steady_state(np.array([initial_force]))
        out = np.empty(command.size)
        for k, value in enumerate(command):
            state, force = self.step(state, np.array([value]))
            out[k] = force[0]
        return out


def _transfer_function(actuator: ActuatorModel):
    import control

    if actuator.order == 1:
        return control.tf([1.0], [actuator.time_constant_s, 1.0])
    w = actuator.omega_n
    return control.tf([w * w], [1.0, 2.0 * actuator.damping_ratio * w, w * w])


def discretize_actuator(actuator: ActuatorModel, dt: float) -> DiscreteActuator:
    """ZOH-discretise the finger's force loop with python-control.

    Parameters
    ----------
    actuator
        The continuous model.
    dt
        Step, s.

    Examples
    --------
    >>> from circuitlab.grasp.parameters import ActuatorModel
    >>> finger = discretize_actuator(ActuatorModel(time_constant_s=0.1), 1e-3)
    >>> round(float(finger.a[0, 0]), 9) == round(math.exp(-0.01), 9)
    True
    """
    import control

    system = control.sample_system(control.ss(_transfer_function(actuator)), dt, method="zoh")
    return DiscreteActuator(
        a=np.asarray(system.A, dtype=float), b=np.asarray(system.B, dtype=float),
        c=np.asarray(system.C, dtype=float), d=np.asarray(system.D, dtype=float),
        dt=float(dt), max_force_n=actuator.max_force_n,
    )


def step_response_closed_form(actuator: ActuatorModel, time: np.ndarray) -> np.ndarray:
    """Unit-step response of the continuous loop in closed form (the test oracle), shaped like ``time``.

    ``1 - exp(-t/τ)``; second order: ``1 - exp(-ζωt)·(cos ωd t + ζ/sqrt(1-ζ²)·sin ωd t)`` (ζ < 1),
    ``1 - (1 + ωt)·exp(-ωt)`` (ζ = 1), and the two-real-pole form (ζ > 1).

    Parameters
    ----------
    actuator
        The continuous model (its saturation is not applied).
    time
        Times after the step, s.

    Examples
    --------
    One time constant after the step, ``1 − 1/e`` (first order) and ``1 − 2/e`` (critically damped):

    >>> t = np.array([0.1])
    >>> step_response_closed_form(ActuatorModel(time_constant_s=0.1), t).round(6)
    array([0.632121])
    >>> step_response_closed_form(ActuatorModel(order=2, time_constant_s=0.1, damping_ratio=1.0), t).round(6)
    array([0.264241])
    """
    t = np.asarray(time, dtype=float)
    if actuator.order == 1:
        return 1.0 - np.exp(-t / actuator.time_constant_s)
    w, z = actuator.omega_n, actuator.damping_ratio
    if z < 1.0:
        wd = w * math.sqrt(1.0 - z * z)
        return 1.0 - np.exp(-z * w * t) * (np.cos(wd * t) + z / math.sqrt(1.0 - z * z) * np.sin(wd * t))
    if z == 1.0:
        return 1.0 - (1.0 + w * t) * np.exp(-w * t)
    root = math.sqrt(z * z - 1.0)
    p1, p2 = -w * (z - root), -w * (z + root)
    return 1.0 + (p2 * np.exp(p1 * t) - p1 * np.exp(p2 * t)) / (p1 - p2)
