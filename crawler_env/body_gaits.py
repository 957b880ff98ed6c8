"""Gaits of a continuous body: a peristaltic travelling wave of stretch and grip (paper, section 4).

An action ``a`` in ``[-1, 1]^4`` decodes to

* stretch ``phi(t, xi) = 1 + A (a0 + 1) / 2 * sin(theta)``, ``theta = 2 pi (t / T - k a1 xi / L)``
  (amplitude up to ``max_amplitude < 1``, so the stretch stays positive; ``k a1`` waves along the
  body, negative for a wave running backwards);
* grip ``g(t, xi) = g_min + (1 - g_min) (1 + d sin(theta + pi a3)) / 2`` with depth
  ``d = (a2 + 1) / 2``, scaling the dry friction ``mu_forward``, ``mu_backward`` (times the weight
  per unit length) at every point of the body.

Like ``DiscreteGaitSpace`` it is a ``crawler_env.tasks.GaitSpace``: ``decode``, ``sample`` (a batch
of bodies as solver arrays), ``actuation_cost``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import validation as check
from .models import DEFAULT_STEPS, GRAVITY, ContinuousCrawler, gravity_force, sample_bodies
from .sampled import SampledCrawler

__all__ = ["BodyGaitSpace", "DecodedBody"]


@dataclass(frozen=True)
class DecodedBody:
    """Stretch and grip of a batch of body gaits (human-readable, for reports).

    Attributes:
        t: step ends over one period, s, shape (N + 1,).
        xi: cell midpoints of the reference body, m, shape (C,).
        stretch: ``phi`` at ``t`` and ``xi``, shape (B, N + 1, C).
        grips: grip at mid-step and ``xi``, shape (B, N, C).
    """

    t: np.ndarray
    xi: np.ndarray
    stretch: np.ndarray
    grips: np.ndarray

    def to_dict(self, g: int = 0) -> dict:
        """Gait g as JSON-ready lists: ``t`` (N + 1,), ``xi_m`` (C,), ``stretch`` (N + 1, C), ``grips`` (N, C)."""
        g_stretch, g_grips = self.stretch[g].tolist(), self.grips[g].tolist()
        return {"t": self.t.tolist(), "xi_m": self.xi.tolist(), "stretch": g_stretch, "grips": g_grips}


@dataclass(frozen=True)
class BodyGaitSpace:
    """Travelling-wave gaits of a continuous body of length ``length`` with dry friction.

    Attributes:
        length: reference body length L, m.
        density: mass per unit reference length, kg/m.
        mu_forward, mu_backward: dry friction coefficients (times the weight per length) resisting
            forward / backward slip at full grip.
        period: actuation period T, s.
        max_amplitude: largest stretch amplitude A, in (0, 1).
        max_waves: largest number of waves k along the body.
        grip_min: lowest grip, in [0, 1].
        cells: body cells of the discretisation.
    """

    length: float = 0.1
    density: float = 1.0
    mu_forward: float = 0.2
    mu_backward: float = 0.5
    period: float = 0.5
    max_amplitude: float = 0.3
    max_waves: float = 2.0
    grip_min: float = 0.1
    cells: int = 24

    def __post_init__(self) -> None:
        for name in ("length", "density", "period", "max_waves"):
            object.__setattr__(self, name, check.positive(name, getattr(self, name)))
        object.__setattr__(self, "period", check.period(self.period))
        for name in ("mu_forward", "mu_backward"):
            object.__setattr__(self, name, check.non_negative(name, getattr(self, name)))
        if not 0 < check.finite("max_amplitude", self.max_amplitude) < 1:
            raise ValueError("max_amplitude must lie in (0, 1) so that the stretch stays positive")
        object.__setattr__(self, "grip_min", check.unit_interval("grip_min", self.grip_min))
        object.__setattr__(self, "cells", check.count("cells", self.cells, 1, 1 << 16))

    @property
    def dim(self) -> int:
        """Length of an action vector: amplitude, waves, grip depth, grip phase."""
        return 4

    @property
    def velocity_unit(self) -> float:
        """``max_amplitude * length / period`` (m/s): the scale of body velocities."""
        return self.max_amplitude * self.length / self.period

    @property
    def max_shape_speed(self) -> float:
        """A bound on the speed of any body point relative to the barycentre (m/s): two points move
        apart at most at ``int |phi_t| dxi <= L A 2 pi / T``, and the barycentre's speed is an average
        of the points'."""
        return self.length * self.max_amplitude * 2 * np.pi / self.period

    @property
    def max_actuation_cost(self) -> float:
        """A bound on ``actuation_cost``: ``|phi_t| T / max_amplitude <= 2 pi``."""
        return (2 * np.pi) ** 2

    def check_actions(self, actions: np.ndarray) -> np.ndarray:
        """Validate a batch of actions, shape (B, 4) or (4,); NaN or infinite entries raise; clipped."""
        return check.actions(actions, self.dim)

    def _wave(self, a: np.ndarray):
        """Stretch and grip of actions ``a`` (..., 4) as functions of ``(t, xi)``; the parameters broadcast
        against t and xi, so one action gives the crawler's fields and a batch (B, 1, 1, 4) the decoded ones."""
        amp, waves = self.max_amplitude * (a[..., 0] + 1) / 2, self.max_waves * a[..., 1]
        depth, phase = (a[..., 2] + 1) / 2, np.pi * a[..., 3]
        T, L, gmin = self.period, self.length, self.grip_min

        def wave(t, xi, shift):
            # sin(2 pi (t / T - waves xi / L) + shift), as sin(a - b) = sin a cos b - cos a sin b: the sines
            # are taken on t's and xi's own grids, not on their (batch, time, cell) product (4x faster)
            a, b = 2 * np.pi * np.asarray(t) / T, 2 * np.pi * waves * np.asarray(xi) / L - shift
            return np.sin(a) * np.cos(b) - np.cos(a) * np.sin(b)

        def stretch(t, xi):
            return 1 + amp * wave(t, xi, 0.0)

        def grip(t, xi):
            return gmin + (1 - gmin) * 0.5 * (1 + depth * wave(t, xi, phase))

        return stretch, grip

    def crawler(self, action: np.ndarray, context: np.ndarray | None = None, check_attractor: bool = True) -> ContinuousCrawler:
        """One gait as its ``ContinuousCrawler``; context ``[slope, friction_scale, mass_scale]``."""
        a = self.check_actions(action)
        if a.shape[0] != 1:
            raise ValueError("crawler takes one action")
        slope, fscale, mscale = check.contexts(np.array([0.0, 1.0, 1.0]) if context is None else context, 1)[0]
        stretch, grip = self._wave(a[0])
        rho = self.density * mscale
        weight = rho * GRAVITY * fscale
        return ContinuousCrawler(
            body=(0.0, self.length),
            density=rho,
            stretch=stretch,
            period=self.period,
            mu_plus=lambda t, xi: self.mu_forward * weight * grip(t, xi),
            mu_minus=lambda t, xi: self.mu_backward * weight * grip(t, xi),
            slope=float(slope),
            cells=self.cells,
            check_attractor=check_attractor,
        )

    def sample(
        self, actions: np.ndarray, context: np.ndarray | None = None, n_steps: int = DEFAULT_STEPS, validate: bool = True
    ) -> SampledCrawler:
        """The batch of bodies of these actions as solver arrays, all at once through the models' own
        body sampler (``models.sample_bodies``, as ``ContinuousCrawler.sample``); no crawler is built or
        re-checked, and a body without attractor is reported by the solver per gait.

        Args:
            actions: shape (B, 4) or (4,).
            context: per gait ``[slope, friction_scale, mass_scale]``, shape (B, 3) or (3,).
            validate: False for actions (B, 4), contexts (B, 3) and ``n_steps`` already checked
                (``check_actions``, ``validation.contexts``), as ``GaitTask`` passes them.
        """
        a = self.check_actions(actions) if validate else actions
        B = a.shape[0]
        if validate:
            ctx = check.contexts(np.array([0.0, 1.0, 1.0]) if context is None else context, B)
            n = check.count("n_steps", n_steps, 4, 1 << 20)
        else:
            ctx, n = context, n_steps
        slope, fscale, mscale = ctx[:, 0], ctx[:, 1], ctx[:, 2]
        body = self.decode(a, n)
        dxi = np.full(self.cells, self.length / self.cells)
        with np.errstate(over="ignore", invalid="ignore"):  # an overflow raises in sample_bodies, with the reason
            rho = self.density * mscale
            weight = (rho * GRAVITY * fscale)[:, None, None]
            mu_p = self.mu_forward * weight * body.grips
            mu_m = self.mu_backward * weight * body.grips
            load = np.repeat(gravity_force(rho * self.length, slope)[:, None], n, axis=1)
            cell_mass = rho[:, None] * dxi[None]
        return sample_bodies(np.full(B, self.period), body.t, dxi, cell_mass, body.stretch, mu_p, mu_m, 0.0, 0.0, load)

    def decode(self, actions: np.ndarray, n_steps: int = DEFAULT_STEPS) -> DecodedBody:
        """Stretch and grip of each action on the solver grid and the cell midpoints."""
        a = self.check_actions(actions)
        t = np.linspace(0.0, self.period, n_steps + 1)
        tm = 0.5 * (t[1:] + t[:-1])
        xi = (np.arange(self.cells) + 0.5) * self.length / self.cells
        stretch, grip = self._wave(a[:, None, None, :])  # (B, time, cell) by broadcasting
        return DecodedBody(t, xi, stretch(t[None, :, None], xi[None, None]), grip(tm[None, :, None], xi[None, None]))

    def actuation_cost(self, actions: np.ndarray, n_steps: int = DEFAULT_STEPS) -> np.ndarray:
        """Mean over the period and the body of ``(phi' T / max_amplitude)^2`` (dimensionless), shape (B,)."""
        body = self.decode(actions, n_steps)
        rate = np.diff(body.stretch, axis=1) / (self.period / n_steps) * self.period / self.max_amplitude
        return (rate**2).mean(axis=(1, 2))
