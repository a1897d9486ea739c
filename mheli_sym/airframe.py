"""Airframe descriptions: the data every model is built from (no CasADi here).

An :class:`Airframe` is frozen, in SI units, and always stores its rotors in the geometry form
(positions, axes, spins). The paper's form (contribution matrix E with arms d_i, eqs. 4-5) is converted
on loading: rotor i sits at ``(e_3i d_i, -e_2i d_i, 0)`` with axis up (``e_1i = +1``) and spins CCW when
``e_4i = +1`` (nose-right yaw), which reproduces eqs. (4)-(5) exactly.

See MODEL-CONVENTIONS.md for the file format.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .allocation import contribution_matrix, derive_allocation, effectiveness
from .frames import STANDARD_GRAVITY, Spin


@dataclass(frozen=True)
class Rotor:
    """One rotor-motor unit.

    Attributes
    ----------
    name : str
    position : (3,) position of the rotor hub in FRD [m], relative to the CoG.
    axis : (3,) unit thrust direction in FRD (``[0, 0, -1]`` is up).
    direction : Spin, CW or CCW seen from above.
    thrust_coefficient : K_T [N / (rad/s)^2], T = K_T w^2 (eq. 7).
    torque_coefficient : C_Q [N m / (rad/s)^2], reaction torque magnitude C_Q w^2 (eq. 7).
    motor_time_constant : tau_m [s], first-order motor w_dot = (motor_gain U - w) / tau_m (eq. 8 as read).
    motor_gain : steady-state rotor speed per unit command [rad/s].
    """

    name: str
    position: np.ndarray
    axis: np.ndarray
    direction: Spin
    thrust_coefficient: float
    torque_coefficient: float
    motor_time_constant: float
    motor_gain: float


@dataclass(frozen=True)
class Airframe:
    """A multirotor: rigid body, rotors, optional drag and explicit allocation.

    Attributes
    ----------
    name : identifier (used as the C prefix of generated code).
    mass : [kg].
    inertia : (3, 3) symmetric positive definite, FRD, about the CoG [kg m^2].
    rotors : tuple of :class:`Rotor`.
    gravity : [m/s^2].
    drag : (3,) K_D per body axis [N / (m/s)^2] (eq. 6).
    allocation_matrix : (N, 4) explicit D_s (eq. 9) or None (derived from the effectiveness).
    declared_contribution : (4, N) E as written in a paper-form file, or None.
    source : the file it was loaded from, if any.
    """

    name: str
    mass: float
    inertia: np.ndarray
    rotors: tuple[Rotor, ...]
    gravity: float = STANDARD_GRAVITY
    drag: np.ndarray = field(default_factory=lambda: np.zeros(3))
    allocation_matrix: np.ndarray | None = None
    declared_contribution: np.ndarray | None = None
    source: str | None = None

    @property
    def n_rotors(self) -> int:
        return len(self.rotors)

    @property
    def rotor_names(self) -> tuple[str, ...]:
        return tuple(r.name for r in self.rotors)

    @property
    def positions(self) -> np.ndarray:
        """(N, 3) rotor positions in FRD [m]."""
        return np.array([r.position for r in self.rotors], dtype=float)

    @property
    def axes(self) -> np.ndarray:
        """(N, 3) unit thrust directions in FRD."""
        a = np.array([r.axis for r in self.rotors], dtype=float)
        return a / np.linalg.norm(a, axis=1, keepdims=True)

    @property
    def spins(self) -> np.ndarray:
        """(N,) +1 for CCW, -1 for CW."""
        return np.array([int(r.direction) for r in self.rotors], dtype=float)

    @property
    def thrust_coefficients(self) -> np.ndarray:
        return np.array([r.thrust_coefficient for r in self.rotors], dtype=float)

    @property
    def torque_coefficients(self) -> np.ndarray:
        return np.array([r.torque_coefficient for r in self.rotors], dtype=float)

    @property
    def motor_time_constants(self) -> np.ndarray:
        return np.array([r.motor_time_constant for r in self.rotors], dtype=float)

    @property
    def motor_gains(self) -> np.ndarray:
        return np.array([r.motor_gain for r in self.rotors], dtype=float)

    @property
    def effectiveness(self) -> np.ndarray:
        """(6, N) body wrench ``Fx Fy Fz Mx My Mz`` per newton of rotor thrust (see allocation.py)."""
        return effectiveness(
            self.positions,
            self.axes,
            self.spins,
            self.torque_coefficients / self.thrust_coefficients,
        )

    @property
    def contribution(self) -> np.ndarray:
        """(4, N) contribution matrix E (thrust-up, roll, pitch, yaw), entries in {-1, 0, 1}."""
        if self.declared_contribution is not None:
            return np.array(self.declared_contribution, dtype=float)
        return contribution_matrix(self.effectiveness)

    @property
    def allocation(self) -> np.ndarray:
        """(N, 4) allocation matrix D_s of eq. (9): U = D_s u."""
        if self.allocation_matrix is not None:
            return np.array(self.allocation_matrix, dtype=float)
        return derive_allocation(self.effectiveness)

    @property
    def is_tilted(self) -> bool:
        """True when any rotor axis is not vertical (lateral forces: the 6xN form is needed)."""
        return bool(np.any(np.abs(self.axes[:, :2]) > 1e-12))
