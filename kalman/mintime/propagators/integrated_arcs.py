"""Arcs of any single-input control-affine system, integrated with their variational equation.

The Hamiltonian field ``F(w) = (f(z, u), -(df/dz)^T p)`` and its Jacobian are
generated with SymPy once per system
(:func:`~kalman.mintime.propagators.arc_fields.numpy_fields`) and integrated with
SciPy's ``DOP853`` (the integrator of :func:`kalman.simulation.simulate.simulate`).
Singular arcs use the singular control in state-feedback form ``u_s(z)`` or,
where the costate cannot be eliminated, in costate form ``u_s(z, p)``
integrated jointly with the costate equations.

A singular arc is admissible only while ``u_min <= u_s <= u_max``.  Where the
propagator knows the bounds, an element of a batch whose singular control,
at a state the integrator evaluates, is not finite or lies outside the
*abandon band* (the bounds widened by the width of the control range on each
side, :func:`abandon_band`) is abandoned: its field is set to zero for the
rest of the integration and its result is ``nan`` (rejected by the search).
Without this an arc heading for a pole of ``u_s`` (where the order-one
denominator ``{{H1, H0}, H1}`` vanishes) forces the whole batch's step size
towards zero.  The band is wider than the bounds so that the integrator's
trial stages near an arc that ends on a bound do not abandon it; whether an
answer's singular control stays within the bounds themselves is decided by
the certificate (:func:`kalman.mintime.certificates.certificate.certify`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np

from kalman.codegen.hamiltonian import HamiltonianNumerics
from kalman.errors import ModelError, ParameterError
from kalman.mintime.propagators.arc_fields import bound_integrator, field_kernel, numpy_fields
from kalman.mintime.propagators.propagation import (
    INTEGRATION_TOLERANCE,
    ROUGH_TOLERANCE,
    ArcStep,
    Propagator,
)
from kalman.systems.system import ControlSystem

__all__ = ["IntegratedArcs", "abandon_band"]


def abandon_band(bounds: tuple[float, float]) -> tuple[float, float]:
    """``(u_min - w, u_max + w)``, ``w = u_max - u_min``: where an integrated singular arc is abandoned.

    Parameters
    ----------
    bounds : tuple of float
        ``(u_min, u_max)``.
    """
    low, high = (float(b) for b in bounds)
    width = high - low
    return low - width, high + width


def _nan_safe(fields, finite: np.ndarray, B: int, m: int):
    """The field evaluator of a batch of which only the ``finite`` elements were integrated."""

    def evaluate(w: np.ndarray, jacobian: bool = True):
        F = np.full((B, m), np.nan)
        DF = np.full((B, m, m), np.nan) if jacobian else None
        if fields is not None:
            F_sub, DF_sub = fields(w[finite], jacobian)
            F[finite] = F_sub
            if jacobian:
                DF[finite] = DF_sub
        return F, DF

    return evaluate


def _abandoned_nan(fields, abandoned: np.ndarray):
    """The field evaluator of a batch in which the ``abandoned`` elements are ``nan``."""

    def evaluate(w: np.ndarray, jacobian: bool = True):
        F, DF = fields(w, jacobian)
        F[abandoned] = np.nan
        if jacobian:
            DF[abandoned] = np.nan
        return F, DF

    return evaluate


class IntegratedArcs(Propagator):
    """Arcs of a general system, integrated numerically with their variational equation.

    The Hamiltonian field ``F(w) = (f(z, u), -(df/dz)^T p)`` and its Jacobian
    ``DF`` are generated with SymPy once per system (with ``u`` the bound, or
    the singular control ``u_s(z)`` substituted after differentiation); the
    batch ``(w, Psi)`` is integrated as one system in the normalised time
    ``s = t/tau`` with DOP853.  Where only the state is needed (reaching the
    target, sampling) the state ``z`` and its transition matrix ``Phi`` are
    integrated alone.
    """

    def __init__(
        self,
        system: ControlSystem,
        parameters: Mapping[str, float],
        numerics: HamiltonianNumerics,
        bounds: tuple[float, float] | None = None,
    ) -> None:
        self.numerics = numerics
        self.band = None if bounds is None else abandon_band(bounds)
        self.values = system.parameter_values(parameters)
        self._bang, self._singular = numpy_fields(system)
        self.costate_form = numerics.singular_costate_feedback is not None
        if numerics.singular_feedback is None and not self.costate_form:
            self._singular = None
        self.n = system.dimension
        self._system = system
        self._P = np.array(self.values, dtype=float)
        real = self._P.dtype == np.float64 and self._P.shape == (len(self.values),)
        #: the compiled field of each part (``None``: the NumPy code), made on first use
        self._kernels: dict[int, Callable | None] = {} if real else {0: None, 1: None}
        #: the compiled DOP853 loop on each part's kernel (``None``: SciPy's), made on first use
        self._integrators: dict[int, Callable | None] = {}

    def _integrate(
        self,
        w0,
        control,
        singular,
        tau,
        s_eval,
        part: int = 0,
        variational=True,
        tolerance=None,
    ):
        """Integrate ``(w, Psi)`` for every element over ``s in [0, 1]``; values at ``s_eval``.

        ``part`` 0 is the Hamiltonian system in ``w = (z, p)``, 1 the state
        equation alone; without ``variational`` the transition matrix is skipped.
        When the batch fails (an arc runs into a singularity of its field, e.g.
        a singular control leaving its domain), its elements are integrated one
        by one and those that fail are ``nan``; so is an element whose singular
        control leaves the abandon band (see the module docstring).  Nothing is
        raised: the search rejects ``nan`` members (a batch may hold one), and
        the callers that need a trajectory (:func:`kalman.mintime.solution.sample_trajectory`,
        the certificate) refuse or fail it.
        """
        from scipy.integrate import solve_ivp

        B, m = w0.shape
        tau = np.asarray(tau, dtype=float)
        sing = np.asarray(singular, dtype=bool)
        u = np.asarray(control, dtype=float)
        finite = np.all(np.isfinite(w0), axis=1) & np.isfinite(tau)
        if not finite.all():  # elements already lost (nan) stay nan; the others are integrated
            ws = np.full((len(s_eval), B, m), np.nan)
            Psis = np.full((len(s_eval), B, m, m), np.nan) if variational else None
            fields = None
            if finite.any():
                sub = self._integrate(
                    w0[finite], u[finite], sing[finite], tau[finite],
                    s_eval, part, variational, tolerance,
                )  # fmt: skip
                ws[:, finite] = sub[0]
                if variational:
                    Psis[:, finite] = sub[1]
            return ws, Psis, _nan_safe(sub[2] if finite.any() else None, finite, B, m)

        abandoned = np.zeros(B, dtype=bool)
        if part not in self._kernels:
            self._kernels[part] = field_kernel(self._system, part)
        kernel = self._kernels[part]
        no_jacobian = np.empty((0, m, m))
        u_c, sing_c = np.ascontiguousarray(u), np.ascontiguousarray(sing)
        rows = np.flatnonzero(sing)
        # the singular control is watched where it is one (not on arcs taking a stand-in control)
        watched = rows.size > 0 and self._singular is not None
        watched = watched and not (part == 1 and self.costate_form)

        def compiled(w: np.ndarray, jacobian: bool = True) -> tuple[np.ndarray, np.ndarray | None]:
            if self._singular is None and rows.size:
                raise ModelError("singular: this system has no singular control")
            F = np.empty((B, m))
            DF = np.empty((B, m, m)) if jacobian else no_jacobian
            us = np.empty(B)
            kernel(np.ascontiguousarray(w, dtype=float), u_c, sing_c, self._P, F, DF, us, jacobian)
            if watched:
                us = us[rows]
                outside = ~np.isfinite(us)
                if self.band is not None:
                    outside |= (us < self.band[0]) | (us > self.band[1])
                abandoned[rows[outside]] = True
            if abandoned.any():
                F[abandoned] = 0.0
                if jacobian:
                    DF[abandoned] = 0.0
            return F, DF if jacobian else None

        def fields(w: np.ndarray, jacobian: bool = True) -> tuple[np.ndarray, np.ndarray | None]:
            cols = list(w.T)
            F = np.empty((B, m))
            DF = np.empty((B, m, m)) if jacobian else None
            bang = ~sing
            if np.any(bang):
                F_fn, DF_fn = self._bang[part]
                args = (*(c[bang] for c in cols), u[bang], *self.values)
                F[bang] = F_fn(*args)
                if jacobian:
                    DF[bang] = DF_fn(*args).reshape(-1, m, m)
            if np.any(sing):
                if self._singular is None:
                    raise ModelError("singular: this system has no singular control")
                F[sing], DF_sing, us = self._singular_fields([c[sing] for c in cols], u[sing], part)
                if jacobian:
                    DF[sing] = DF_sing
                if us is not None:
                    outside = ~np.isfinite(us)
                    if self.band is not None:
                        outside |= (us < self.band[0]) | (us > self.band[1])
                    abandoned[np.flatnonzero(sing)[outside]] = True
            if abandoned.any():
                F[abandoned] = 0.0
                if jacobian:
                    DF[abandoned] = 0.0
            return F, DF

        if kernel is not None:
            fields = compiled  # noqa: F811 - the same values, compiled

        if kernel is not None and part not in self._integrators:
            self._integrators[part] = bound_integrator(kernel)
        integrator = self._integrators.get(part) if kernel is not None else None
        if integrator is not None:
            if self._singular is None and rows.size:
                raise ModelError("singular: this system has no singular control")
            watch = np.zeros(B, dtype=bool)
            if watched:
                watch[rows] = True
            ws, Psis = integrator(
                w0, u_c, sing_c, self._P, tau, s_eval, variational,
                tolerance or INTEGRATION_TOLERANCE, watch,
                (-np.inf, np.inf) if self.band is None else self.band,
            )  # fmt: skip
            lost = ~np.all(np.isfinite(ws[-1]), axis=1)
            return ws, Psis, (_abandoned_nan(fields, lost) if lost.any() else fields)

        tau_rows, tau_blocks, cut = tau[:, None], tau[:, None, None], B * m

        def rhs(s: float, y: np.ndarray) -> np.ndarray:
            w = y[:cut].reshape(B, m)
            if not variational:
                return (tau_rows * fields(w, False)[0]).ravel()
            F, DF = fields(w)
            out = np.empty(y.size)  # (tau F, tau DF Psi), written in place
            np.multiply(tau_rows, F, out=out[:cut].reshape(B, m))
            np.multiply(tau_blocks, DF @ y[cut:].reshape(B, m, m), out=out[cut:].reshape(B, m, m))
            return out

        y0 = w0.ravel()
        if variational:
            y0 = np.concatenate([y0, np.broadcast_to(np.eye(m), (B, m, m)).ravel()])
        sol = solve_ivp(
            rhs,
            (0.0, 1.0),
            y0,
            method="DOP853",
            rtol=tolerance or INTEGRATION_TOLERANCE,
            atol=tolerance or INTEGRATION_TOLERANCE,
            t_eval=s_eval,
        )
        if not sol.success:
            if B == 1:
                ys = np.full((len(s_eval), y0.size), np.nan)
            else:  # integrate element by element; the elements that fail become nan
                parts = [
                    self._integrate(
                        w0[b : b + 1], control[b : b + 1], singular[b : b + 1], tau[b : b + 1],
                        s_eval, part, variational, tolerance,
                    )
                    for b in range(B)
                ]  # fmt: skip
                ws = np.concatenate([q[0] for q in parts], axis=1)
                Psis = np.concatenate([q[1] for q in parts], axis=1) if variational else None
                return ws, Psis, fields
        else:
            ys = sol.y.T  # (len(s_eval), size)
        ws = ys[:, : B * m].reshape(-1, B, m)
        Psis = ys[:, B * m :].reshape(-1, B, m, m) if variational else None
        if abandoned.any():
            ws = ws.copy()
            ws[:, abandoned] = np.nan
            if variational:
                Psis = Psis.copy()
                Psis[:, abandoned] = np.nan
            return ws, Psis, _abandoned_nan(fields, abandoned)
        return ws, Psis, fields

    def _singular_fields(self, cols: list, given: np.ndarray, part: int):
        """``F``, ``DF`` and ``u_s`` on singular arcs (see
        :func:`~kalman.mintime.propagators.arc_fields.numpy_fields`).

        ``cols`` are the columns of ``w`` (part 0) or ``z`` (part 1).  In costate
        form the state alone (part 1) takes the ``given`` constant control: the
        starting points of the search, never an answer; ``u_s`` is then ``None``.
        """
        law, gradient, costate_form = self._singular
        n, values = self.n, self.values
        F_fn, DF_fn = self._bang[part]
        m = len(cols)
        if part == 1 and costate_form:
            args = (*cols, given, *values)
            return F_fn(*args), DF_fn(*args).reshape(-1, m, m), None
        inputs = cols if costate_form else cols[:n]
        us = law(*inputs, *values)[:, 0]
        zero = np.zeros_like(us)
        drift = F_fn(*cols, zero, *values)
        rate = F_fn(*cols, zero + 1.0, *values) - drift  # dF/du (F is affine in u)
        DF = DF_fn(*cols, us, *values).reshape(-1, m, m)
        DF += rate[:, :, None] * gradient(*inputs, *values)[:, None, :m]
        return drift + us[:, None] * rate, DF, us

    def step(self, z0, p0, control, singular, tau) -> ArcStep:
        """Integrate ``(w, Psi)`` over each arc (DOP853)."""
        w0 = np.concatenate([z0, p0], axis=-1)
        ws, Psis, fields = self._integrate(w0, control, singular, tau, np.array([1.0]))
        w1 = ws[-1]
        F, _ = fields(w1)
        n = self.n
        return ArcStep(w1[:, :n], w1[:, n:], Psis[-1], F)

    def states(self, z0, control, singular, times, costate=None) -> np.ndarray:
        """Integrated states at ``times``; every arc must use the same relative grid.

        ``costate`` (``(B, n)``, the costate at each arc start) is needed by
        singular arcs in costate form; see :meth:`joint_states`.
        """
        if costate is not None:
            return self.joint_states(z0, costate, control, singular, times)[..., : self.n]
        times = np.asarray(times, dtype=float)
        tau = times[:, -1]
        if np.any(tau <= 0):
            raise ParameterError("times: the last sample of every arc must be at a positive time")
        fractions = times / tau[:, None]
        s_eval = fractions[0]
        if not np.allclose(fractions, s_eval):
            raise ParameterError("times: integrated arcs need the same relative sample grid")
        ws, _, _ = self._integrate(z0, control, singular, tau, s_eval, 1, False)
        return np.moveaxis(ws, 0, 1)

    def joint_states(self, z0, p0, control, singular, times) -> np.ndarray:
        """States and costates ``(z, p)`` at ``times`` (shape ``(B, m, 2n)``), integrated jointly.

        Rows of ``p0`` that are ``nan`` (bang arcs, whose states do not depend
        on the costate) start from ``p = 0``.
        """
        times = np.asarray(times, dtype=float)
        tau = times[:, -1]
        fractions = times / tau[:, None]
        s_eval = fractions[0]
        if not np.allclose(fractions, s_eval):
            raise ParameterError("times: integrated arcs need the same relative sample grid")
        w0 = np.concatenate([z0, np.nan_to_num(np.asarray(p0, dtype=float))], axis=-1)
        ws, _, _ = self._integrate(w0, control, singular, tau, s_eval, 0, False)
        return np.moveaxis(ws, 0, 1)

    def state_step(self, z0, control, singular, tau, costate=None):
        """End states, ``Phi`` and end rates from the state equation alone (DOP853).

        With ``costate`` (``(B, n)`` at the arc starts) the state and costate are
        integrated jointly (singular arcs in costate form); without it such arcs
        take their constant ``control`` (starting points only).
        """
        if costate is not None:
            out = self.step(
                z0, np.nan_to_num(np.asarray(costate, dtype=float)), control, singular, tau
            )
            n = self.n
            return out.state, out.jacobian[:, :n, :n], out.rate[:, :n]
        ws, Phis, fields = self._integrate(z0, control, singular, tau, np.array([1.0]), 1)
        z1 = ws[-1]
        return z1, Phis[-1], fields(z1, False)[0]

    def rough_state_step(self, z0, control, singular, tau):
        """:meth:`state_step` at ``ROUGH_TOLERANCE`` (the starting points of the shooting)."""
        ws, Phis, fields = self._integrate(
            z0, control, singular, tau, np.array([1.0]), 1, True, ROUGH_TOLERANCE
        )
        z1 = ws[-1]
        return z1, Phis[-1], fields(z1, False)[0]
