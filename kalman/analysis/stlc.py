r"""Small-time local controllability (STLC) of a control-affine system at an equilibrium.

The system is ``dz/dt = f0(z) + sum_i u_i f_i(z)`` with analytic fields,
``f0(z0) = 0`` and controls in ``[-1, 1]^m`` (any bounded set with ``0`` in its
interior gives the same answers).  It is STLC at ``z0`` when, for every
``T > 0``, the points reachable from ``z0`` by time ``T`` fill a
neighbourhood of ``z0``.  Three outcomes, never two: proved STLC (the theorem
and the brackets that prove it), not STLC (a computed obstruction), or
inconclusive (what was tried and why it did not decide).

Sufficient conditions, tried in this order:

* **Linearisation** (Lee & Markus 1967): ``rank(B | AB | ... | A^{n-1} B) = n``
  with ``A = Df0(z0)``, ``B = (f_1(z0) | ... | f_m(z0))``.
* **Sussmann's condition S(theta)** (Sussmann 1987, *A general theorem on
  local controllability*): a bracket ``B`` of the fields is *bad* when the
  drift appears an odd number of times ``d0`` in it and every input an even
  number ``d_i``, *good* otherwise; its ``theta``-degree is
  ``theta d0 + sum_i d_i``.  If the Lie algebra rank condition (LARC) holds at
  ``z0`` and, for some ``theta`` in ``[0, 1]``, every bad ``B`` has
  ``beta(B)(z0) = sum_sigma sigma(B)(z0)`` (``sigma`` permuting the inputs) in
  the span of the good brackets of lower ``theta``-degree at ``z0``, the system
  is STLC.  For a driftless system every bad bracket contains ``f0 = 0``, and
  this is the theorem of Chow (1939) and Rashevskii (1938).
* **Hermes' condition** (single input; Hermes 1982, proved sufficient by
  Sussmann 1983): LARC and ``S^{2k}(z0) ⊆ S^{2k-1}(z0)`` for every ``k >= 1``,
  where ``S^j`` is the span of the brackets in which ``f1`` appears at most
  ``j`` times.

Obstructions (each a proof that the system is not STLC):

* **Sussmann's necessary condition** (single input; Sussmann 1983, *Lie
  brackets and local controllability: a sufficient condition for
  scalar-input systems*; restated by Beauchard & Marbach 2018): if the system
  is STLC, ``[f1, [f1, f0]](z0)`` lies in ``S^1(z0)``, the span of
  ``ad_{f0}^k f1(z0)`` (``(-A)^k b``, the reachable space of the
  linearisation).  The covector ``c`` orthogonal to ``S^1(z0)`` with
  ``c . [f1, [f1, f0]](z0) != 0`` is the direction of the quadratic drift.
* **A monotone coordinate**: a covector ``c`` with ``c . f_i = 0`` for every
  input and ``c . f0(z) >= 0`` for every real ``z`` (proved by SymPy's sign
  assumptions): ``c . z`` never decreases, so ``z0 - eps c`` is never reached.
  A conserved ``c . z`` (``c . f0 = 0`` too) is the same argument both ways.
* **A Lie algebra of rank < n**, computed completely: when every bracket of
  some length ``L`` vanishes identically so does every longer one (the
  brackets of length ``L + 1`` are spanned by ``[f_i, B]`` with ``|B| = L``),
  the brackets of length ``< L`` span the Lie algebra, and a rank ``< n`` at
  ``z0`` confines the reachable set to an orbit of lower dimension (Nagano
  1966, Sussmann 1973).

Why finitely many brackets decide Sussmann's condition: every bracket is a
combination of Hall (Lyndon) basis brackets with the same number of each
field, so badness and degree can be read on the basis
(:func:`kalman.analysis.brackets.iterated_brackets`).  Once the good basis
brackets of ``theta``-degree ``<= D`` span ``R^n`` at ``z0``, every bad bracket
of higher degree is in their span; the bad brackets of degree ``<= D`` have
length at most ``floor((D - 2)/theta) + 2``, so computing brackets up to that
length checks the condition completely (``theta > 0``; ``theta = 0`` needs a
Lie algebra computed completely as above).  The depth is the accessibility
index (the first length at which the brackets span ``R^n`` at ``z0``), raised
until the good brackets span too, capped at :data:`MAX_DEPTH` and
:data:`MAX_BRACKETS`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from enum import StrEnum
from fractions import Fraction

import sympy as sp

from kalman.analysis.brackets import BracketTerm
from kalman.analysis.stlc_conditions import (
    BracketValues,
    Condition,
    exact,
    hermes_condition,
    in_span,
    independent,
    kalman_columns,
    monotone_coordinate,
    span_rank,
    sussmann_condition,
)
from kalman.errors import ModelError
from kalman.systems.canonical import is_zero
from kalman.systems.system import ControlSystem

__all__ = [
    "MAX_BRACKETS",
    "MAX_DEPTH",
    "THETAS",
    "STLCResult",
    "STLCTest",
    "STLCVerdict",
    "stlc",
]

#: longest bracket computed (a documented cap: past it the answer may be inconclusive)
MAX_DEPTH = 8
#: most basis brackets computed (two letters stay below it up to length 10, three up to 5)
MAX_BRACKETS = 300
#: the weights ``theta`` of Sussmann's condition tried after ``theta = 1``, in order
#: (``0`` decides only when the Lie algebra is computed completely)
THETAS = tuple(Fraction(t) for t in ("3/4", "2/3", "1/2", "1/3", "1/4", "0"))

#: functions that are not analytic where their argument vanishes or changes sign
_NON_ANALYTIC = (
    sp.Abs, sp.sign, sp.Piecewise, sp.Heaviside, sp.Min, sp.Max, sp.floor, sp.ceiling,
    sp.frac, sp.DiracDelta, sp.re, sp.im, sp.arg,
)  # fmt: skip


class STLCVerdict(StrEnum):
    """The three outcomes of :func:`stlc`."""

    STLC = "STLC"
    NOT_STLC = "not STLC"
    INCONCLUSIVE = "inconclusive"


@dataclass(frozen=True)
class STLCTest:
    """One test tried by :func:`stlc`.

    Attributes
    ----------
    name : str
        The theorem (``"linearisation"``, ``"Sussmann S(1)"``, ``"Hermes"``...).
    outcome : str
        ``"holds"`` (it proves its conclusion), ``"fails"`` (its hypothesis is
        false, computed completely) or ``"undecided"``.
    note : str
        One line built from the computation.
    """

    name: str
    outcome: str
    note: str


@dataclass(frozen=True)
class STLCResult:
    """What :func:`stlc` decided, and from what.

    Attributes
    ----------
    verdict : STLCVerdict
    method : str
        The theorem that decided (``"none"`` when inconclusive).
    reason : str
        One line built from the computed predicates.
    point : Mapping[str, sympy.Expr]
        The equilibrium ``z0``, by state name.
    kalman_rank : int
        Rank of the Kalman matrix of the linearisation at ``z0``.
    accessibility_index : int or None
        The first bracket length at which the brackets span ``R^n`` at ``z0``
        (``None``: not within the brackets computed; not needed when the
        linearisation decides).
    depth : int
        The longest bracket computed.
    nilpotent : int or None
        A length at which every bracket vanishes identically (the brackets
        computed then span the Lie algebra).
    brackets : tuple of BracketTerm
        For ``STLC``: ``n`` brackets independent at ``z0`` (good ones for
        Sussmann's condition); for ``not STLC`` by Sussmann's necessary
        condition: the bracket ``[f1, [f1, f0]]``.
    neutralised : tuple of str
        The bad brackets not vanishing at ``z0`` that Sussmann's condition checked.
    theta : Fraction or None
        The weight of the Sussmann condition that proved STLC.
    covector : tuple of sympy numbers or None
        The direction ``c`` of an obstruction (``c . z`` cannot decrease, or
        carries the quadratic drift).
    tests : tuple of STLCTest
        Every test tried, in order.
    """

    verdict: STLCVerdict
    method: str
    reason: str
    point: Mapping[str, sp.Expr]
    kalman_rank: int
    accessibility_index: int | None
    depth: int
    nilpotent: int | None
    brackets: tuple[BracketTerm, ...]
    neutralised: tuple[str, ...]
    theta: Fraction | None
    covector: tuple[sp.Expr, ...] | None
    tests: tuple[STLCTest, ...]


def _non_analytic(expr: sp.Expr, point: Mapping[sp.Symbol, sp.Expr]) -> str | None:
    """Why ``expr`` may fail to be analytic near ``point`` (``None``: it is analytic)."""
    for kind in _NON_ANALYTIC:
        if expr.has(kind):
            return kind.__name__
    for power in expr.atoms(sp.Pow):
        base, exponent = power.args
        at = base.subs(point)
        if not exponent.is_integer and at.is_positive is not True:
            return f"{sp.sstr(power)}: a non-integer power of a base not positive at z0"
        if exponent.is_integer and exponent.is_negative and at.is_zero is not False:
            return f"{sp.sstr(power)}: a pole at z0"
    for log in expr.atoms(sp.log):
        if log.args[0].subs(point).is_positive is not True:
            return f"{sp.sstr(log)}: a logarithm of an argument not positive at z0"
    return None


def _prepare(system: ControlSystem, point, parameters):
    """The system with its parameters substituted, its affine split and ``z0`` (refusals)."""
    if not isinstance(system, ControlSystem):
        raise ModelError(f"system: must be a ControlSystem, got {type(system).__name__}")
    if parameters:
        system = system.substitute(dict(parameters))
    if system.parameters:
        names = [p.name for p in system.parameters]
        raise ModelError(
            f"stlc: give a value for every parameter of {system.name}, missing {names}"
        )
    if system.time in system.field.free_symbols:
        raise ModelError(
            f"stlc: the field of {system.name} depends on the time {system.time}; "
            "STLC is decided here for autonomous systems"
        )
    if not system.controls:
        raise ModelError(f"stlc: {system.name} has no control")
    split = system.control_affine()
    names = {s.name for s in system.states}
    given = {
        (k if isinstance(k, str) else getattr(k, "name", str(k))): v
        for k, v in (point or {}).items()
    }
    unknown = sorted(set(given) - names)
    if unknown:
        raise ModelError(f"point: {unknown} are not states of {system.name}")
    z0 = {}
    for s in system.states:
        raw = given.get(s.name, 0)
        value = sp.nsimplify(raw) if isinstance(raw, float) else sp.sympify(raw)
        if not value.is_number or value.is_real is not True:
            raise ModelError(f"point: {s.name} must be a real number, got {raw!r}")
        z0[s] = value
    for column in (split.drift, *split.inputs):
        for e in column:
            why = _non_analytic(e, z0)
            if why is not None:
                raise ModelError(f"stlc: the field of {system.name} is not analytic at z0 ({why})")
    rest = [exact(e.subs(z0)) for e in split.drift]
    if any(not is_zero(e) for e in rest):
        raise ModelError(
            f"stlc: z0 is not an equilibrium of {system.name}: f0(z0) = {sp.sstr(rest)}"
        )
    return system, split, z0


def _axes(n: int) -> list[tuple[sp.Integer, ...]]:
    """``e_1, -e_1, e_2, -e_2, ...``."""
    return [
        tuple(sp.Integer(sign if j == i else 0) for j in range(n))
        for i in range(n)
        for sign in (1, -1)
    ]


def _summary(conditions: Sequence[Condition]) -> str:
    """The notes of conditions that did not hold, those with one note grouped."""
    grouped: dict[str, list[str]] = {}
    for c in conditions:
        grouped.setdefault(c.note, []).append(c.name)
    return "; ".join(f"{', '.join(names)}: {note}" for note, names in grouped.items())


def stlc(
    system: ControlSystem,
    point: Mapping[str, object] | None = None,
    parameters: Mapping[str, object] | None = None,
    *,
    max_depth: int = MAX_DEPTH,
    thetas: Sequence[Fraction] = THETAS,
) -> STLCResult:
    """Decide small-time local controllability at an equilibrium: proved, refuted, or neither.

    Parameters
    ----------
    system : ControlSystem
        Control-affine, autonomous, analytic near ``point``; controls in
        ``[-1, 1]^m``.
    point : Mapping[str, number], optional
        The equilibrium ``z0`` by state name (default: the origin); values are
        kept exact (a float is read as the rational it prints).
    parameters : Mapping[str, number], optional
        A value for every parameter of ``system``.
    max_depth : int
        The longest bracket computed (default :data:`MAX_DEPTH`; at most
        :data:`MAX_BRACKETS` brackets in all).
    thetas : sequence of Fraction
        The weights of Sussmann's condition tried after ``theta = 1``.

    Returns
    -------
    STLCResult

    Raises
    ------
    ModelError
        For a system that is not control-affine, depends on time, has no
        control or parameters without values, is not analytic at ``z0``, for
        a ``z0`` that is not an equilibrium, a bad ``max_depth`` or a
        ``theta`` outside ``[0, 1]``.

    Examples
    --------
    >>> import sympy as sp
    >>> from kalman import ControlSystem
    >>> x, y, u = sp.symbols("x y u", real=True)
    >>> stlc(ControlSystem.from_equations("cubic", {x: u, y: x**3}, [u])).verdict
    <STLCVerdict.STLC: 'STLC'>
    >>> stlc(ControlSystem.from_equations("square", {x: u, y: x**2}, [u])).reason
    'y never decreases (its rate x**2 is >= 0 for every state and control): not STLC; ...'
    """
    if not isinstance(max_depth, int) or isinstance(max_depth, bool) or max_depth < 1:
        raise ModelError(f"max_depth: must be a positive integer, got {max_depth!r}")
    thetas = [Fraction(t) for t in thetas]
    if any(not 0 <= t <= 1 for t in thetas):
        raise ModelError(f"thetas: each theta must lie in [0, 1], got {[str(t) for t in thetas]}")
    system, split, z0 = _prepare(system, point, parameters)
    n, m, states = system.dimension, len(system.controls), system.states
    fields = (sp.Matrix(split.drift), *(sp.Matrix(g) for g in split.inputs))
    basis = BracketValues(fields, states, z0)
    kalman = kalman_columns(split.drift, split.inputs, z0, states)
    rank = span_rank(kalman)
    tests: list[STLCTest] = []
    index: int | None = None

    def result(verdict, method, reason, brackets=(), neutralised=(), theta=None, covector=None):
        return STLCResult(
            verdict, method, reason, {s.name: v for s, v in z0.items()}, rank, index,
            basis.depth, basis.nilpotent, tuple(brackets), tuple(neutralised), theta, covector,
            tuple(tests),
        )  # fmt: skip

    linear = f"the Kalman matrix of the linearisation at z0 has rank {rank} of {n}"
    tests.append(STLCTest("linearisation", "holds" if rank == n else "fails", linear))
    if rank == n:
        words = [(0,) * k + (i,) for i in range(1, m + 1) for k in range(n)]
        chosen = independent(words, {w: basis.value(w) for w in words}, n)
        return result(
            STLCVerdict.STLC, "linearisation (Lee & Markus 1967)", f"{linear}: STLC",
            [basis.term(w) for w in chosen],
        )  # fmt: skip
    # the accessibility index, then on until the good brackets span (and [f1, [f1, f0]])
    while basis.grow(max_depth, MAX_BRACKETS):
        if index is None and basis.rank() == n:
            index = basis.depth
        if index is not None and basis.depth >= 3 - (m > 1) and basis.rank(good_only=True) == n:
            break
    access = (
        f"the brackets span R^{n} at z0 from length {index} (the accessibility index)"
        if index is not None
        else f"the brackets up to length {basis.depth} span {basis.rank()} of {n} dimensions at z0"
    )
    tests.append(STLCTest("LARC", "holds" if index is not None else "undecided", access))
    found = _obstructions(system, split, basis, kalman, index, tests)
    if found is not None:
        method, reason, brackets, covector = found
        return result(STLCVerdict.NOT_STLC, method, reason, brackets, covector=covector)
    if index is None:
        return result(STLCVerdict.INCONCLUSIVE, "none", f"{access}; no obstruction found")
    # sufficient conditions: theta = 1 at this depth, then with more brackets Sussmann's for
    # the other weights and Hermes'; every one is tried and reported, the first holding decides
    conditions = [sussmann_condition(basis, Fraction(1), n)]
    if conditions[0].outcome != "holds":
        while basis.grow(max_depth, MAX_BRACKETS):
            pass
        conditions += [sussmann_condition(basis, t, n) for t in thetas if t != 1]
        if m == 1:
            conditions.append(hermes_condition(basis, n))
    tests += [STLCTest(c.name, c.outcome, c.note) for c in conditions]
    proof = next((c for c in conditions if c.outcome == "holds"), None)
    if proof is None:
        return result(
            STLCVerdict.INCONCLUSIVE, "none",
            f"no sufficient condition holds and no obstruction was found ({_summary(conditions)})",
        )  # fmt: skip
    if proof.theta is None:
        method = "Hermes' condition (Hermes 1982; Sussmann 1983)"
    elif all(is_zero(e) for e in split.drift):
        method = "Chow-Rashevskii theorem (driftless: bad brackets vanish; LARC)"
    else:
        method = f"Sussmann's condition S(theta) (Sussmann 1987), theta = {proof.theta}"
    return result(
        STLCVerdict.STLC,
        method,
        f"{proof.note}: STLC",
        proof.spanning,
        proof.neutralised,
        proof.theta,
    )


def _obstructions(system, split, basis: BracketValues, kalman, index, tests):
    """``(method, reason, brackets, covector)`` of the first obstruction found, or ``None``.

    Every obstruction found is recorded in ``tests`` and named in the reason.
    """
    n, m = system.dimension, len(system.controls)
    found = []
    if index is None and basis.nilpotent is not None:
        why = (
            f"every bracket of length {basis.nilpotent} vanishes identically, so the Lie algebra "
            f"is spanned by shorter ones, of rank {basis.rank()} < {n} at z0: the reachable set "
            "lies in an orbit of lower dimension"
        )
        tests.append(STLCTest("Lie algebra rank", "fails", why))
        found.append(
            ("Lie algebra rank (orbit theorem; Nagano 1966, Sussmann 1973)", why, (), None)
        )
    candidates = list(_axes(n))
    if m == 1 and (0, 1, 1) in basis.values:
        quadratic = basis.values[(0, 1, 1)]
        label = basis.term((0, 1, 1)).label
        if in_span(quadratic, kalman):
            tests.append(STLCTest("Sussmann necessary", "holds", f"{label}(z0) lies in S^1(z0)"))
        else:
            normal = sp.Matrix.hstack(*kalman).T.nullspace()
            c = next(v for v in normal if (v.T * quadratic)[0] != 0)
            c = tuple(exact(e) for e in c)
            why = (
                f"{label}(z0) = {sp.sstr(list(quadratic))} is not in S^1(z0), the span of "
                f"ad_f0^k f1(z0) (rank {span_rank(kalman)}); the covector {sp.sstr(list(c))} "
                "orthogonal to S^1(z0) meets it"
            )
            tests.append(STLCTest("Sussmann necessary", "fails", why))
            found.append(
                ("Sussmann's necessary condition (Sussmann 1983)", why, (basis.term((0, 1, 1)),), c)
            )
            candidates += [c, tuple(-e for e in c)]
    monotone = monotone_coordinate(split.drift, split.inputs, system.states, candidates)
    if monotone is not None:
        covector, why = monotone
        tests.append(STLCTest("monotone coordinate", "holds", why))
        found.insert(0, ("monotone coordinate", why, (), covector))
    if not found:
        return None
    method, first, brackets, covector = found[0]
    reason = f"{first}: not STLC" + "".join(f"; {f[1]}" for f in found[1:])
    return method, reason, brackets, covector
