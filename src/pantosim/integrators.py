"""Newmark-family time integration constants: average acceleration and HHT-α."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Newmark:
    """Constants of the HHT-α method (α = 0 is Newmark's average acceleration).

    The equation of motion is enforced at t_{n+1+α}:
    M a_{n+1} + (1+α)(C v_{n+1} + K u_{n+1}) − α(C v_n + K u_n) = (1+α) F_{n+1} − α F_n,
    with β = (1−α)²/4 and γ = (1−2α)/2 (unconditionally stable, second order for α ∈ [−1/3, 0]).
    """

    dt: float
    alpha: float = 0.0

    @property
    def beta(self) -> float:
        return (1.0 - self.alpha) ** 2 / 4.0

    @property
    def gamma(self) -> float:
        return 0.5 - self.alpha

    @property
    def mass_factor(self) -> float:
        """Coefficient of M in the effective matrix, 1/(β dt²)."""
        return 1.0 / (self.beta * self.dt**2)

    @property
    def velocity_factor(self) -> float:
        """γ/(β dt): the velocity's sensitivity to the new displacement, 1/s."""
        return self.gamma / (self.beta * self.dt)

    @property
    def damping_factor(self) -> float:
        """Coefficient of C in the effective matrix, (1+α) γ/(β dt)."""
        return (1.0 + self.alpha) * self.velocity_factor

    @property
    def stiffness_factor(self) -> float:
        """Coefficient of K (and of the contact stiffness) in the effective matrix, 1+α."""
        return 1.0 + self.alpha


def from_case(run) -> Newmark:
    """The integrator named by a case's ``[run]`` section."""
    return Newmark(dt=run.dt, alpha=run.hht_alpha if run.integrator == "hht" else 0.0)
