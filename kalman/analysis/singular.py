"""Singular arcs of minimum-time problems in state-feedback form.

On a singular arc of a single-input control-affine system the switching
function ``H1 = p . f1`` vanishes on an interval, so do its time derivatives
``D_k``, with ``D_0 = H1`` and ``D_{k+1} = {D_k, H0}`` as long as the control
does not appear (``{D_k, H1}`` vanishes on the arc).  The first ``k`` with
``{D_k, H1} != 0`` is odd, ``k = 2q - 1``, and ``q`` is the *order* of the arc;
``D_{k+1} = {D_k, H0} + u {D_k, H1} = 0`` gives the singular control in
costate form (:func:`kalman.analysis.pontryagin.singular_control` is the case
``q = 1``).

Every ``D_k`` is linear in the costate.  The conditions ``D_0 = ... = D_k = 0``
together with the normalisation of the Hamiltonian, ``H0 = -p0`` (``H = 0`` at
a free final time: ``H0 = 1`` for a normal extremal, ``p0 = -1``, and ``H0 = 0``
for an abnormal one), are linear equations ``A(z) p = b`` for the costate.
Where ``n`` of them are independent they fix the costate as a function of
the state (Cramer's rule), the remaining equations become the *singular
surface* in the state space, and substituting ``p(z)`` gives the singular
control as a state feedback ``u_s(z)``.  For the swimmer in shear of Moreau et al. (2021) the
costate cancels already (``u_s = 0``); for a vehicle in a linear cross-current
the elimination gives the navigation law of Zermelo.  Where fewer than ``n``
equations are independent the costate is not determined by the state and the
control stays in costate form (the solver then integrates it jointly with
the costate equations).

The generalised Legendre--Clebsch (Kelley) condition for the maximum of
``H`` reads ``(-1)^q d/du (d^{2q} H1/dt^{2q}) <= 0``, i.e.
``(-1)^(q+1) {D_k, H1} >= 0`` along the arc (Kelley, Kopp & Moyer 1967;
Krener 1977).
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from kalman.analysis.pontryagin import Hamiltonian, hamiltonian
from kalman.latex.printer import latex_display
from kalman.runtime.derivation_cache import cached_derivation
from kalman.systems.canonical import canonical
from kalman.systems.system import ControlSystem

__all__ = ["SingularFeedback", "singular_feedback", "system_singular_feedback"]

#: highest order of singular arc looked for (``q``); ``D_k`` up to ``k = 2 MAX_ORDER - 1``
MAX_ORDER = 3


@dataclass(frozen=True)
class SingularFeedback:
    """The singular control of a minimum-time problem, eliminated to state feedback.

    Attributes
    ----------
    order : int or None
        ``q``: the control first appears in ``d^{2q} H1/dt^{2q}``; ``None``
        when it does not appear up to ``q = MAX_ORDER`` (no singular control).
    derivatives : tuple of sympy expressions
        ``D_0 = H1, D_1, ..., D_{2q-1}`` (each ``D_{k+1} = {D_k, H0}``).
    costate_form : sympy expression or None
        ``u_s(z, p) = -{D_k, H0} / {D_k, H1}`` with ``k = 2q - 1``.
    control : sympy expression or None
        ``u_s(z)``, free of the costate, where the elimination succeeds.
    costate : tuple of sympy expressions or None
        A costate ``p(z)`` of a normal extremal on the arc, up to a positive
        factor (``None`` when not determined by the state).
    surface : tuple of sympy expressions
        Equations ``g(z) = 0`` of the singular surface (empty: any state).
    validity : sympy relational or bool
        Where the formulas hold: the determinant of the costate equations and
        ``{D_k, H1}`` do not vanish.
    kelley : sympy expression or None
        ``(-1)^(q+1) {D_k, H1}`` at ``p(z)`` (``>= 0`` on an optimal arc), or
        in costate form when ``p(z)`` is not determined.
    abnormal : sympy expression or None
        ``det A(z)``: abnormal singular arcs (``H0 = 0``) can only lie where it vanishes.
    note : str
        One line on what was found, built from the computation.
    bracket_drift, bracket_input : sympy expressions or None
        ``{D_k, H0}`` and ``{D_k, H1}``: ``d^{2q} H1/dt^{2q} = bracket_drift + u bracket_input``.
    """

    order: int | None
    derivatives: tuple[sp.Expr, ...]
    costate_form: sp.Expr | None
    control: sp.Expr | None
    costate: tuple[sp.Expr, ...] | None
    surface: tuple[sp.Expr, ...]
    validity: sp.Basic
    kelley: sp.Expr | None
    abnormal: sp.Expr | None
    note: str
    bracket_drift: sp.Expr | None = None
    bracket_input: sp.Expr | None = None

    @property
    def kelley_sign(self) -> int:
        """``(-1)^(q+1)``: the Kelley condition is ``kelley_sign * bracket_input >= 0``."""
        return 1 if self.order is None or self.order % 2 == 1 else -1

    @property
    def state_feedback(self) -> bool:
        """Whether the singular control is known as a function of the state alone."""
        return self.control is not None

    def _repr_latex_(self) -> str:
        """``u_s(z)`` (or the costate form) as LaTeX (Jupyter)."""
        shown = self.control if self.control is not None else self.costate_form
        return latex_display(sp.nan if shown is None else shown)


def _simplified(expr: sp.Expr) -> sp.Expr:
    """A compact form (``cancel`` then trigonometric simplification)."""
    return _trigonometric_compact(sp.cancel(sp.together(expr)))


def _trigonometric_compact(cancelled: sp.Expr) -> sp.Expr:
    """:func:`_simplified` of an expression already in cancelled form."""
    out = cancelled
    if out.has(sp.sin, sp.cos, sp.tan):
        out = sp.trigsimp(out)
    return sp.factor_terms(out)


def _generic_point(symbols) -> dict:
    """A fixed rational point with distinct, unremarkable coordinates."""
    return {s: sp.Rational(7 + 3 * i, 11 + 2 * i) for i, s in enumerate(sorted(symbols, key=str))}


def _vanishes(expr: sp.Expr) -> bool:
    """Whether ``expr`` is identically zero.

    A non-zero value at a generic rational point (30 digits) settles "no";
    otherwise the expression is expanded and simplified.
    """
    if expr == 0:
        return True
    value = sp.N(expr.subs(_generic_point(expr.free_symbols)), 30)
    if value.is_number and abs(value) > sp.Float("1e-20", 30):
        return False
    return sp.simplify(sp.expand(expr)) == 0


#: longest formula written into a one-line note
NOTE_CHARACTERS = 120


def _shown(name: str, expr: sp.Expr) -> str:
    """``name = formula``, or its size when the formula is too long for one line."""
    text = sp.sstr(expr)
    if len(text) <= NOTE_CHARACTERS:
        return f"{name} = {text}"
    return f"{name} = a formula of {sp.count_ops(expr)} operations (see the derive record)"


def _linear_rows(exprs, p) -> sp.Matrix:
    """The coefficient rows of expressions linear and homogeneous in ``p``."""
    return sp.Matrix([[sp.expand(e).coeff(q) for q in p] for e in exprs])


#: expressions with more operations than this are left unsimplified (structure, not timing)
SIMPLIFY_OPS = 400

#: cancelled forms with more operations than this are not given to ``trigsimp``, whose cost
#: grows steeply with the size of its input (structure, not timing): a small product whose
#: factors ``cancel`` multiplies out is kept as a product
TRIGSIMP_OPS = 1000


def _compact(expr: sp.Expr) -> sp.Expr:
    """:func:`_simplified` for small expressions; larger ones are only made common-denominator.

    An expression is large when it has more than :data:`SIMPLIFY_OPS` operations, or when its
    cancelled form (what ``trigsimp`` would be given) has more than :data:`TRIGSIMP_OPS`.
    """
    if sp.count_ops(expr) > SIMPLIFY_OPS:
        return sp.together(expr)
    cancelled = sp.cancel(sp.together(expr))
    if sp.count_ops(cancelled) > TRIGSIMP_OPS:
        return sp.together(expr)
    return _trigonometric_compact(cancelled)


def _generic_rank(A: sp.Matrix, symbols) -> int:
    """The rank of ``A`` at a fixed generic rational point (the generic rank, exactly)."""
    return A.subs(_generic_point(symbols)).rank()


def _eliminate(ham: Hamiltonian, derivatives, drift_part, input_part, sign: int):
    """Solve ``D_0 = ... = D_k = 0``, ``H0 = 1`` for ``p(z)`` and substitute (Cramer's rule).

    Returns ``(control, kelley, costate, surface, abnormal, validity, how)``;
    the first four are ``None``/empty when fewer than ``n`` conditions are
    independent.
    """
    p = ham.costates
    n = len(p)
    rows = [ham.H0, *derivatives]
    A = _linear_rows(rows, p)
    symbols = A.free_symbols
    chosen: list[int] = [0]
    for r in range(1, len(rows)):
        if len(chosen) == n:
            break
        if _generic_rank(A.extract([*chosen, r], list(range(n))), symbols) == len(chosen) + 1:
            chosen.append(r)
    if len(chosen) < n or _generic_rank(A.extract([0], list(range(n))), symbols) == 0:
        how = (
            f"costate not determined by the state ({len(chosen)} of {n} conditions "
            "independent): costate form"
        )
        return None, None, None, (), None, sp.Ne(input_part, 0), how
    square = A.extract(chosen, list(range(n)))
    det = _compact(square.det(method="berkowitz"))
    # p(z) = adj(A) b / det; det^2 p(z) = det adj(A) b has the sign of p(z)
    p_of_z = [_compact(v * det) for v in square.adjugate()[:, 0]]
    at = dict(zip(p, p_of_z))
    surface = []
    for r in range(len(rows)):
        if r not in chosen:
            g = _compact(rows[r].subs(at))
            if not _vanishes(g):
                surface.append(g)
    denominator = _compact(input_part.subs(at))
    if _vanishes(denominator):
        how = (
            "the control's coefficient {D_k, H1} vanishes once the costate is eliminated "
            f"from {len(rows)} linear conditions: no state feedback; costate form"
        )
        return None, None, None, (), None, sp.Ne(input_part, 0), how
    control = _compact(-drift_part.subs(at) / denominator)
    validity = sp.And(sp.Ne(det, 0), sp.Ne(denominator, 0))
    how = f"costate eliminated from {len(rows)} linear conditions"
    return control, _compact(sign * denominator), tuple(p_of_z), tuple(surface), det, validity, how


def singular_feedback(ham: Hamiltonian) -> SingularFeedback:
    """Order, state-feedback singular control, surface and Kelley condition (Kelley 1964).

    Parameters
    ----------
    ham : Hamiltonian
        From :func:`kalman.analysis.pontryagin.hamiltonian`.

    Returns
    -------
    SingularFeedback
    """
    p = ham.costates
    derivatives = [ham.H1]
    k = None
    for index in range(2 * MAX_ORDER):
        if not _vanishes(ham.bracket(derivatives[-1], ham.H1)):
            k = index
            break
        derivatives.append(ham.bracket(derivatives[-1], ham.H0))
    if k is None or k % 2 == 0:
        what = (
            "{D_k, H1} vanishes identically, so the control does not appear"
            if k is None
            else f"the control first appears in an even derivative (k = {k})"
        )
        return SingularFeedback(
            order=None,
            derivatives=tuple(derivatives),
            costate_form=None,
            control=None,
            costate=None,
            surface=(),
            validity=sp.false,
            kelley=None,
            abnormal=None,
            note=f"no singular control: {what} in the derivatives of H1 "
            f"up to order {2 * MAX_ORDER}",
        )
    q = (k + 1) // 2
    Dk = derivatives[k]
    drift_part = ham.bracket(Dk, ham.H0)
    input_part = ham.bracket(Dk, ham.H1)
    costate_form = _simplified(-drift_part / input_part)
    sign = 1 if q % 2 == 1 else -1
    kelley_costate = canonical(sign * input_part, collect=p)
    costate = None
    surface: tuple[sp.Expr, ...] = ()
    abnormal = None
    validity: sp.Basic = sp.Ne(input_part, 0)
    control = kelley = None
    how = ""
    if not costate_form.free_symbols & set(p):
        control, kelley = costate_form, kelley_costate
        how = "the costate cancels"
    if control is None:
        control, kelley, costate, surface, abnormal, validity, how = _eliminate(
            ham, derivatives[: k + 1], drift_part, input_part, sign
        )
    if control is not None and not how:
        how = "state feedback"
    if control is not None:
        shown = _shown("u_s", control)
    else:
        shown = _shown("u_s(z, p)", costate_form)
    where = f"; surface {[sp.sstr(g) for g in surface]}" if surface else ""
    return SingularFeedback(
        order=q,
        derivatives=tuple(derivatives[: k + 1]),
        costate_form=costate_form,
        control=control,
        costate=costate,
        surface=surface,
        validity=validity,
        kelley=kelley if kelley is not None else kelley_costate,
        abnormal=abnormal,
        note=f"singular arcs of order {q}: {shown} ({how}){where}",
        bracket_drift=drift_part,
        bracket_input=input_part,
    )


@cached_derivation("singular-feedback")
def system_singular_feedback(system: ControlSystem) -> SingularFeedback:
    """:func:`singular_feedback` of the minimum-time Hamiltonian of ``system``.

    Derived once per run: ``kalman derive``'s singular-control record, the minimum-time
    solver (:func:`kalman.codegen.hamiltonian.symbolic_hamiltonian`) and ``kalman show``
    read it from the run's derivation cache
    (:func:`kalman.runtime.derivation_cache.cached_derivation`) where there is one.

    Raises
    ------
    KalmanError
        As :func:`kalman.analysis.pontryagin.hamiltonian` (several controls, a field not
        affine in the control).
    """
    return singular_feedback(hamiltonian(system))
