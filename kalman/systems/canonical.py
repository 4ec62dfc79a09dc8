"""A compact, deterministic canonical form for derived expressions.

Trigonometric polynomials in one angle ``phi`` are written as
``P(C) + S Q(C)`` with ``C = cos(g phi)``, ``S = sin(g phi)`` (``g`` the
greatest common multiple of the angles present), using Chebyshev's
``cos(k a) = T_k(cos a)`` and ``sin(k a) = sin(a) U_{k-1}(cos a)``.  When one
of ``P``, ``Q`` vanishes the other is factored over the rationals and every
factor is turned back into multiple angles, so e.g. a determinant reads
``u (E - 1) (E cos 2theta - 1)^2 (E cos 4theta + 2 cos 2theta + E + 4)/32``.
Otherwise the expression is left as an expanded sum of multiple angles.
The form depends on the expression alone, so every run prints the same text.
"""

from __future__ import annotations

from functools import lru_cache, reduce

import sympy as sp
from sympy.simplify.fu import TR8

from kalman.latex.plain_text import sympy_value
from kalman.systems.intervals import certainly_nonzero

__all__ = ["canonical", "canonical_matrix", "is_zero", "multiple_angles", "zero_in_normal_form"]


def multiple_angles(expr: sp.Expr) -> sp.Expr:
    """Expand products and powers of ``sin``/``cos`` into sums of multiple angles."""
    previous = None
    out = sp.expand(expr)
    while out != previous:
        previous = out
        out = sp.expand(TR8(out))
    return out


def _single_angle(expr: sp.Expr) -> tuple[sp.Symbol, sp.Rational] | None:
    """The angle ``phi`` and the common step ``g`` if all trig arguments are ``k phi``."""
    angles = set()
    steps = []
    for f in expr.atoms(sp.sin, sp.cos):
        coeff, rest = f.args[0].as_coeff_Mul()
        if not (isinstance(rest, sp.Symbol) and coeff.is_Rational):
            return None
        angles.add(rest)
        steps.append(abs(coeff))
    if len(angles) != 1:
        return None
    step = reduce(sp.gcd, steps)
    return angles.pop(), sp.Rational(step)


def _factor_trig(numer: sp.Expr) -> sp.Expr:
    expanded = multiple_angles(numer)
    found = _single_angle(expanded)
    if found is None:
        return sp.factor(expanded) if not expanded.has(sp.sin, sp.cos) else expanded
    phi, g = found
    C, S = sp.Dummy("C"), sp.Dummy("S")

    def replace(f: sp.Expr) -> sp.Expr:
        k = int(abs(f.args[0].as_coeff_Mul()[0]) / g)
        sign = 1 if f.args[0].as_coeff_Mul()[0] > 0 else -1
        if isinstance(f, sp.cos):
            return sp.chebyshevt(k, C)
        return sign * S * sp.chebyshevu(k - 1, C)

    poly_form = sp.expand(expanded.replace(lambda a: isinstance(a, (sp.sin, sp.cos)), replace))
    P = poly_form.coeff(S, 0)
    Q = poly_form.coeff(S, 1)
    if sp.expand(P) != 0 and sp.expand(Q) != 0:
        return expanded
    base, prefactor = (P, sp.S.One) if sp.expand(Q) == 0 else (Q, sp.sin(g * phi))
    constant, factors = sp.factor_list(sp.expand(base))
    out = constant * prefactor
    back = {C: sp.cos(g * phi)}
    for factor, power in factors:
        out *= sp.factor(multiple_angles(factor.subs(back))) ** power
    return sp.factor_terms(out)


def canonical(expr: sp.Expr, collect: tuple[sp.Symbol, ...] = ()) -> sp.Expr:
    """Canonical form: factored, trigonometric powers reduced to multiple angles.

    With ``collect`` (e.g. the costates of a Hamiltonian) the expression is
    written as a polynomial in those symbols whose coefficients are each in
    canonical form.

    Examples
    --------
    >>> import sympy as sp
    >>> t, E = sp.symbols("theta E")
    >>> canonical(sp.cos(t)**2 - sp.sin(t)**2)
    cos(2*theta)
    >>> canonical(E * sp.sin(t)**2 * sp.cos(t) - sp.cos(t))
    -(E*cos(2*theta) - E + 2)*cos(theta)/2
    """
    return _canonical(sympy_value(expr), tuple(collect))  # a SymPy value: immutable, hashable


@lru_cache(maxsize=4096)
def _canonical(expr: sp.Basic, collect: tuple[sp.Symbol, ...]) -> sp.Expr:
    """:func:`canonical` of a SymPy value, remembered per process: a derivation asks for the
    same form more than once (``det K`` for the Kalman determinant and again as the maximal
    minor of the Kalman rank)."""
    if collect:
        poly = sp.Poly(sp.expand(expr), *collect)
        terms = [
            sp.Mul(*[g**k for g, k in zip(collect, monomial)]) * canonical(coeff)
            for monomial, coeff in sorted(poly.terms())
        ]
        return sp.Add(*terms)
    if not expr.has(sp.sin, sp.cos):
        return sp.factor(sp.cancel(expr))
    numer, denom = sp.fraction(sp.cancel(sp.together(sp.expand(expr))))
    return _factor_trig(numer) / _factor_trig(denom)


def canonical_matrix(matrix: sp.MatrixBase) -> sp.ImmutableMatrix:
    """Apply :func:`canonical` entrywise."""
    return sp.ImmutableMatrix(sp.Matrix(matrix).applyfunc(canonical))


def zero_in_normal_form(expr: sp.Expr) -> bool:
    """Whether ``expr`` is 0 in the multiple-angle normal form (the first test of :func:`is_zero`).

    ``True`` is a proof that ``expr`` vanishes identically; ``False`` proves nothing.
    """
    return multiple_angles(sp.cancel(sp.together(sympy_value(expr)))) == 0


def is_zero(expr: sp.Expr) -> bool:
    """Exact zero test, for trigonometric and algebraic expressions.

    First the multiple-angle normal form: the expression is expanded into
    multiple angles (``TR8``) and rational functions of the other symbols;
    for trigonometric polynomials whose angles are rational multiples of
    independent symbols this is a normal form.  If it is not 0 (radicals, for
    instance, are not normalised by it), ``sympy.simplify`` after
    ``radsimp`` is tried, unless interval arithmetic already proves the
    expression non-zero at a point of its domain
    (:func:`kalman.systems.intervals.certainly_nonzero`): then no
    simplification could find it zero, and ``False`` is returned at once.
    Last, a constant made of inverse trigonometric values gets the exact test
    of :func:`_angle_constant_is_zero`.  ``True`` is a proof that the
    expression vanishes identically (every step preserves equality); ``False``
    is not by itself a proof of the contrary, and the claims checks back it
    with a numeric witness.

    The answer is remembered per expression (the test is exact and deterministic,
    and a check deciding several statements asks it the same question again).
    """
    return _is_zero(sympy_value(expr))


@lru_cache(maxsize=4096)
def _is_zero(expr: sp.Basic) -> bool:
    """:func:`is_zero` of a SymPy value."""
    if zero_in_normal_form(expr):
        return True
    if certainly_nonzero(expr):
        return False
    if sp.simplify(sp.radsimp(expr)) == 0:
        return True
    return _angle_constant_is_zero(expr)


#: inverse trigonometric functions whose constant combinations :func:`_angle_constant_is_zero` decides
_INVERSE_TRIG = (sp.atan, sp.atan2, sp.asin, sp.acos, sp.acot)


def _angle_constant_is_zero(expr: sp.Expr) -> bool:
    """Whether a constant built of angles (``atan(4/3) - 2 atan(1/2)``, ``pi``) is exactly 0.

    A real constant ``e`` is an integer multiple of ``pi`` exactly when
    ``sin(e) = 0``; ``sin`` of a sum of inverse trigonometric values expands
    (``expand_trig``) into algebraic numbers (``sin(atan a) = a / sqrt(1 + a^2)``),
    whose zero test is exact.  With ``|e| < 1`` at 30 digits, far inside
    ``pi``, the multiple is 0.
    """
    if expr.free_symbols or not expr.has(*_INVERSE_TRIG):
        return False
    value = expr.evalf(30)
    if not value.is_real or not abs(value) < 1:
        return False
    sine = sp.expand_trig(sp.sin(expr))
    return sp.simplify(sp.radsimp(sine)) == 0
