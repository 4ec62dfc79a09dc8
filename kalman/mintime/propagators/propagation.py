"""Arcs of a bang/singular control, and the interface of their propagators.

An :class:`Arc` is one piece of a bang/singular control (a bang arc at a
bound of the control, or a singular arc where the switching function vanishes); a
:class:`Propagator` maps a batch of arc starts ``w_0 = (z, p)`` and durations
to the arc ends with their exact sensitivities (:class:`ArcStep`).  The
implementations are in :mod:`kalman.mintime.propagators.arcs` (closed form) and
:mod:`kalman.mintime.propagators.integrated_arcs` (any system).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from kalman.codegen.hamiltonian import HamiltonianNumerics
from kalman.errors import ModelError, ParameterError

__all__ = ["ARC_KINDS", "Arc", "ArcKind", "ArcStep", "Propagator", "arc_costates"]

ArcKind = Literal["min", "max", "singular"]
ARC_KINDS: tuple[str, ...] = ("min", "max", "singular")

#: tolerances of the integrated arcs (those of :func:`kalman.simulation.simulate.simulate`)
INTEGRATION_TOLERANCE = 1e-12
#: tolerance of the integrations that only produce starting points (polished at the above)
ROUGH_TOLERANCE = 1e-8


@dataclass(frozen=True)
class Arc:
    """One arc of a bang/singular control: bang at a bound of ``u``, or singular.

    Attributes
    ----------
    kind : {"min", "max", "singular"}
        Bang at ``u_min`` or ``u_max``, or singular.
    duration : float
        Length of the arc, ``> 0``.
    control : float
        The control on the arc (the bound, or the singular control's value
        where it is constant; ``nan`` for a state-dependent singular control).
    costate : tuple of float, optional
        ``p`` at the start of the arc: needed by a singular arc whose control
        is known only in costate form, ``u_s(z, p)``, which is integrated
        jointly with the costate equations from there.
    """

    kind: ArcKind
    duration: float
    control: float
    costate: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        if self.kind not in ARC_KINDS:
            raise ParameterError(f"kind: must be one of {ARC_KINDS}, got {self.kind!r}")
        if not (math.isfinite(self.duration) and self.duration > 0):
            raise ParameterError(f"duration: must be positive and finite, got {self.duration!r}")
        if self.costate is not None:
            costate = tuple(float(c) for c in self.costate)
            if not costate or not all(math.isfinite(c) for c in costate):
                raise ParameterError("costate: must be a non-empty tuple of finite numbers")
            object.__setattr__(self, "costate", costate)


@dataclass(frozen=True)
class ArcStep:
    """The ends of a batch of arcs.

    Attributes
    ----------
    state, costate : numpy.ndarray, shape ``(B, n)``
    jacobian : numpy.ndarray, shape ``(B, 2n, 2n)``
        ``Psi = d(state, costate)_end / d(state, costate)_start``.
    rate : numpy.ndarray, shape ``(B, 2n)``
        ``d(state, costate)_end / d duration``, the Hamiltonian field at the end.
    """

    state: np.ndarray
    costate: np.ndarray | None
    jacobian: np.ndarray
    rate: np.ndarray


# ---------------------------------------------------------------------------
# propagators
# ---------------------------------------------------------------------------


class Propagator:
    """Maps batches of arc starts and durations to arc ends (see the module docstring).

    ``control`` holds the control value of each arc and ``singular`` marks
    singular arcs (their control is then the singular control).
    """

    numerics: HamiltonianNumerics

    def step(
        self,
        z0: np.ndarray,
        p0: np.ndarray,
        control: np.ndarray,
        singular: np.ndarray,
        tau: np.ndarray,
    ) -> ArcStep:  # pragma: no cover - interface
        """Ends, ``Psi`` and end rates of a batch of arcs."""
        raise NotImplementedError

    def states(
        self, z0: np.ndarray, control: np.ndarray, singular: np.ndarray, times: np.ndarray
    ) -> np.ndarray:  # pragma: no cover - interface
        """States at ``times`` (shape ``(B, m)``, within each arc) along a batch of arcs."""
        raise NotImplementedError

    def state_step(
        self, z0: np.ndarray, control: np.ndarray, singular: np.ndarray, tau: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """End state, state transition matrix ``Phi`` and end rate ``f`` of a batch of arcs."""
        n = z0.shape[-1]
        out = self.step(z0, np.zeros_like(z0), control, singular, tau)
        return out.state, out.jacobian[:, :n, :n], out.rate[:, :n]

    def rough_state_step(
        self, z0: np.ndarray, control: np.ndarray, singular: np.ndarray, tau: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`state_step` at a looser tolerance, for starting points only (default: the same)."""
        return self.state_step(z0, control, singular, tau)

    def chain(
        self,
        z0: np.ndarray,
        p0: np.ndarray | None,
        control: np.ndarray,
        singular: np.ndarray,
        tau: np.ndarray,
        rough: bool = False,
    ) -> list[ArcStep]:
        """The steps of a sequence of arcs (``(B, N)`` controls, flags and durations), in order.

        Arc ``j`` starts where arc ``j - 1`` ends.  With ``p0 = None`` only the
        states are propagated: each step's ``costate`` is ``None``, its
        ``jacobian`` is ``Phi`` and its ``rate`` is ``f`` (:meth:`state_step`, or
        :meth:`rough_state_step` when ``rough``).
        """
        z, p, carry, out = z0, p0, None, []
        for j in range(tau.shape[1]):
            step, carry = self._link(z, p, control[:, j], singular[:, j], tau[:, j], rough, carry)
            z, p = step.state, step.costate
            out.append(step)
        return out

    def terminal_sensitivity(
        self,
        z0: np.ndarray,
        control: np.ndarray,
        singular: np.ndarray,
        tau: np.ndarray,
        lengths: np.ndarray,
        rough: bool = False,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """End states of sequences of arcs and their derivatives in the start and the durations.

        Parameters
        ----------
        z0 : numpy.ndarray, shape ``(B, n)``
        control, singular, tau : numpy.ndarray, shape ``(B, N)``
            As for :meth:`chain`.
        lengths : numpy.ndarray, shape ``(B,)``
            The number of real arcs of each member; the others are empty (duration 0).
        rough : bool
            As for :meth:`chain`.

        Returns
        -------
        z_T : numpy.ndarray, shape ``(B, n)``
        M : numpy.ndarray, shape ``(B, n, n)``
            ``dz(T)/dz(0) = Phi(T, 0)``.
        J : numpy.ndarray, shape ``(B, n, N)``
            ``dz(T)/dtau``: arc ``j``'s field at its end transported to ``T``
            (zero for the empty arcs).
        """
        B, N = tau.shape
        n = z0.shape[1]
        steps = self.chain(z0, None, control, singular, tau, rough=rough)
        active = np.arange(N)[None, :] < lengths[:, None]
        M = np.broadcast_to(np.eye(n), (B, n, n)).copy()
        J = np.empty((B, n, N))
        for j in range(N - 1, -1, -1):
            J[:, :, j] = np.einsum("bij,bj->bi", M, steps[j].rate) * active[:, j, None]
            M = M @ steps[j].jacobian
        return (steps[-1].state if steps else z0), M, J

    def boundary_sensitivity(
        self,
        z0: np.ndarray,
        p0: np.ndarray,
        control: np.ndarray,
        singular: np.ndarray,
        tau: np.ndarray,
        lengths: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(z, p)`` at every arc boundary and its derivative in ``(p(0), tau)``.

        Arguments as for :meth:`terminal_sensitivity`, with the costates ``p0``
        (``(B, n)``) at the start.

        Returns
        -------
        states, costates : numpy.ndarray, shape ``(B, N + 1, n)``
            At the start and after every arc.
        D : numpy.ndarray, shape ``(B, N + 1, 2n, n + N)``
            ``d(z, p)/d(p(0), tau)`` at the same boundaries.
        """
        B, N = tau.shape
        n = z0.shape[1]
        active = np.arange(N)[None, :] < lengths[:, None]
        D = np.zeros((B, 2 * n, n + N))
        D[:, n:, :n] = np.eye(n)
        steps = self.chain(z0, p0, control, singular, tau)
        Ds = [D]
        for j, step in enumerate(steps):
            D = step.jacobian @ D
            D[:, :, n + j] += step.rate * active[:, j, None]
            Ds.append(D)
        states = np.stack([z0, *(s.state for s in steps)], axis=1)
        costates = np.stack([p0, *(s.costate for s in steps)], axis=1)
        return states, costates, np.stack(Ds, axis=1)

    def _link(self, z0, p0, control, singular, tau, rough: bool, carry):
        """One arc of :meth:`chain` and what the next arc may reuse (``carry``; here nothing)."""
        if p0 is None:
            state_step = self.rough_state_step if rough else self.state_step
            z1, Phi, f = state_step(z0, control, singular, tau)
            return ArcStep(z1, None, Phi, f), None
        return self.step(z0, p0, control, singular, tau), None

    def arc_controls(
        self,
        z: np.ndarray,
        control: np.ndarray,
        singular: np.ndarray,
        p: np.ndarray | None = None,
    ) -> np.ndarray:
        """The control actually applied at states ``z`` (``(B, m, n)``) of each arc.

        On singular arcs: ``u_s(z)``, or ``u_s(z, p)`` in costate form (then the
        costates ``p``, same shape as ``z``, are required).
        """
        feedback = self.numerics.singular_feedback
        u = np.broadcast_to(np.asarray(control, dtype=float)[:, None], z.shape[:-1])
        if not np.any(singular):
            return np.array(u)
        if self.numerics.singular_value is not None:  # a constant singular control
            return np.where(np.asarray(singular)[:, None], self.numerics.singular_value, u)
        if feedback is not None:
            return np.where(np.asarray(singular)[:, None], feedback(z), u)
        costate_form = self.numerics.singular_costate_feedback
        if costate_form is None:
            return np.array(u)
        if p is None:
            raise ModelError("singular: a singular arc in costate form needs the costate")
        with np.errstate(invalid="ignore", divide="ignore"):  # rows of bang arcs: unused
            return np.where(np.asarray(singular)[:, None], costate_form(z, p), u)


def arc_costates(prop: Propagator, arcs) -> np.ndarray | None:
    """The starting costates of ``arcs`` where singular arcs are in costate form, else ``None``.

    Shape ``(N, n)``, ``nan`` on arcs that do not need one.

    Raises
    ------
    ParameterError
        A singular arc in costate form without its costate (:attr:`Arc.costate`).
    """
    if not getattr(prop, "costate_form", False):
        return None
    n = prop.n
    out = np.full((len(arcs), n), np.nan)
    for i, arc in enumerate(arcs):
        if arc.kind != "singular":
            continue
        if arc.costate is None or len(arc.costate) != n:
            raise ParameterError(
                f"arcs: singular arc {i} needs its starting costate (Arc.costate, {n} numbers): "
                "its control is known only in costate form"
            )
        out[i] = arc.costate
    return out
