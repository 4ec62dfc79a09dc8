r"""The settings a numerical claim prints, read from its printed formulas.

A numerical claim prints the settings of its experiment (``r=1.5``,
``(x,y)=(1,2)``, ``t\in[0,5\pi]``, ``\SI{10}{\micro\metre}``) and the values it
reports (``y\approx1.4``, ``\SI{30}{\degree}``, ``65\%``).  Each printed formula
is a *setting*: :func:`read_settings` reads every formula a check is given in
the form of the claim's registered one (the same left-hand side, the same kind
of value, the same physical dimension) and returns its exact value, so that the
check runs its experiment with what it was given.  A formula of another form,
a value that is not a number, an empty interval, or a change of a setting the
claim cannot change is refused with one line (:class:`~kalman.errors.ClaimsError`);
nothing is dropped silently.

Values are exact SymPy numbers (decimals are read as rationals).  The *rounding
step* of a printed number is one unit in its last printed digit (``1.4``: 0.1;
``30``: 1), and its *rounding grid* the coarsest of ``10^k`` and ``5 10^k`` that
it is a multiple of, never coarser than the number itself (``65``: 5; ``30``: 10;
``1.4``: 0.1), the precision to which a number printed as "approximately" was
rounded.  Both are read from the digits the formula prints, or, for a number
printed in another form (``\frac{7}{5}``), from its shortest decimal form.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from fractions import Fraction

import sympy as sp

from kalman.errors import ClaimsError, LatexParseError
from kalman.latex.forms import Approximately, PlusMinus
from kalman.latex.notation import Notation
from kalman.latex.parser import parse_printed

__all__ = [
    "PrintedSettings",
    "Setting",
    "Form",
    "decimal_step",
    "read_by_form",
    "read_like",
    "read_settings",
    "rounding_grid",
]

#: a plain decimal numeral, signed
_NUMERAL = re.compile(r"[-+]?\d+(?:\.\d+)?")


def _shortest_decimal(value: sp.Expr) -> str | None:
    """The shortest decimal numeral equal to ``value``, or ``None`` (``1/3``, ``pi/4``)."""
    if not value.is_Rational:
        return None
    fraction = Fraction(int(value.p), int(value.q))
    q, twos, fives = fraction.denominator, 0, 0
    while q % 2 == 0:
        q, twos = q // 2, twos + 1
    while q % 5 == 0:
        q, fives = q // 5, fives + 1
    if q != 1:
        return None
    places = max(twos, fives)
    scaled = abs(fraction.numerator) * 10**places // fraction.denominator
    digits = str(scaled).rjust(places + 1, "0")
    sign = "-" if fraction < 0 else ""
    return sign + (digits[:-places] + "." + digits[-places:] if places else digits)


def _numeral_of(value: sp.Expr, text: str | None) -> str | None:
    """The numeral that states ``value``: ``text`` if it is a plain decimal, else the shortest."""
    if text is not None and _NUMERAL.fullmatch(text.strip().replace(" ", "")):
        return text.strip().replace(" ", "")
    return _shortest_decimal(sp.nsimplify(value))


def decimal_step(value: sp.Expr, text: str | None = None) -> float | None:
    """One unit in the last printed digit of ``value`` (``None`` for an exact non-decimal).

    ``text`` is the numeral as printed (its digits count, ``1.40`` gives 0.01);
    without it, or for a value printed in another form, the shortest decimal
    form of the value is used (``7/5`` gives 0.1).

    Examples
    --------
    >>> decimal_step(sp.Rational(7, 5))
    0.1
    >>> decimal_step(sp.Integer(30), "30")
    1.0
    >>> decimal_step(sp.pi / 4) is None
    True
    """
    numeral = _numeral_of(value, text)
    if numeral is None:
        return None
    body = numeral.lstrip("+-")
    return 10.0 ** -len(body.split(".")[1]) if "." in body else 1.0


def rounding_grid(value: sp.Expr, text: str | None = None) -> float | None:
    """The precision to which a number printed as "approximately" was rounded.

    The coarsest grid ``g`` that ``value`` is a multiple of, with ``g <= |value|``,
    among one unit and five units of its last printed digit and, for a whole number
    (whose trailing zeros may not be significant), ``10^k`` and ``5 10^k``: ``65``
    was rounded to a multiple of 5, ``30`` to one of 10, ``1.4`` to one of 0.1.
    ``None`` where :func:`decimal_step` is ``None``.

    Examples
    --------
    >>> rounding_grid(sp.Integer(65)), rounding_grid(sp.Integer(30)), rounding_grid(sp.Rational(7, 5))
    (5.0, 10.0, 0.1)
    """
    step = decimal_step(value, text)
    if step is None:
        return None
    exact = Fraction(int(value.p), int(value.q)) if value.is_Rational else None
    if exact is None or exact == 0:
        return step
    unit = Fraction(1, round(1 / step)) if step < 1 else Fraction(round(step))
    grids = [unit, 5 * unit]
    if unit >= 1:
        grids += [Fraction(m) * 10**k for k in range(1, 13) for m in (1, 5)]
    fitting = [g for g in grids if g <= abs(exact) and (exact / g).denominator == 1]
    return float(max(fitting, default=unit))


@dataclass(frozen=True)
class Setting:
    """One printed formula of a claim, read as a setting.

    Attributes
    ----------
    key : str
        The check's name for the setting (``"nominal aspect ratio"``).
    text : str
        The formula as given.
    value : object
        Its exact value: a SymPy number, or a tuple of them (a point, the ends of an
        interval, the entries of a vector), or a symbol (a named swept quantity).
    numerals : tuple of str or None
        The printed numeral of each number of ``value`` (``None`` where it is not a
        plain decimal), for :func:`decimal_step` and :func:`rounding_grid`.
    changed : bool
        Whether the value differs from that of the claim's registered formula.
    """

    key: str
    text: str
    value: object
    numerals: tuple[str | None, ...] = ()
    changed: bool = False

    def numbers(self) -> tuple[sp.Expr, ...]:
        """The value as a tuple of numbers (one entry for a scalar)."""
        return self.value if isinstance(self.value, tuple) else (self.value,)

    def floats(self) -> tuple[float, ...]:
        """:meth:`numbers` as floats."""
        return tuple(float(v) for v in self.numbers())

    def steps(self) -> tuple[float | None, ...]:
        """The rounding step of every number (:func:`decimal_step`)."""
        texts = self.numerals or (None,) * len(self.numbers())
        return tuple(decimal_step(v, t) for v, t in zip(self.numbers(), texts, strict=True))

    def grids(self) -> tuple[float | None, ...]:
        """The rounding grid of every number (:func:`rounding_grid`)."""
        texts = self.numerals or (None,) * len(self.numbers())
        return tuple(rounding_grid(v, t) for v, t in zip(self.numbers(), texts, strict=True))


@dataclass(frozen=True)
class PrintedSettings:
    """The settings of a claim, by key, in the order of its printed formulas."""

    claim_id: str
    settings: tuple[Setting, ...] = field(default_factory=tuple)

    def __getitem__(self, key: str) -> Setting:
        for s in self.settings:
            if s.key == key:
                return s
        raise ClaimsError(f"{self.claim_id}: no printed setting {key!r}")

    def all(self, key: str) -> tuple[Setting, ...]:
        """Every setting of that key (a key may be printed more than once, e.g. two horizons)."""
        return tuple(s for s in self.settings if s.key == key)

    @property
    def changed(self) -> tuple[str, ...]:
        """The keys whose printed value differs from the registered one."""
        return tuple(dict.fromkeys(s.key for s in self.settings if s.changed))

    def describe_changes(self) -> str:
        """``key: text; ...`` for every changed setting (empty if none)."""
        return "; ".join(f"{s.key}: {s.text}" for s in self.settings if s.changed)


def _top_level_parts(text: str) -> list[str]:
    """``text`` split at the commas outside brackets and braces."""
    parts, depth, current = [], 0, []
    for char in text:
        if char in "([{":
            depth += 1
        elif char in ")]}":
            depth -= 1
        if char == "," and depth == 0:
            parts.append("".join(current))
            current = []
        else:
            current.append(char)
    parts.append("".join(current))
    return parts


def _right_side(text: str) -> str:
    """The part of a formula after its first top-level relation (``=``, ``\\in``, ``\\approx``)."""
    flat = text.replace(" ", "")
    for mark in (r"\approx", r"\in", "="):
        depth = 0
        for k, char in enumerate(flat):
            depth += char in "([{"
            depth -= char in ")]}"
            if depth == 0 and flat.startswith(mark, k):
                return flat[k + len(mark) :]
    return flat


def _entry_numerals(text: str, count: int) -> tuple[str | None, ...]:
    """The printed numeral of each of ``count`` entries of the value of ``text``."""
    side = _right_side(text)
    side = re.sub(r"\^\{?(?:T|\\top)\}?$", "", side)
    if count > 1 or side[:1] in "([":
        if side[:1] in "([" and side[-1:] in ")]":
            side = side[1:-1]
        parts = _top_level_parts(side)
    else:
        parts = [side]
    if len(parts) != count:
        return (None,) * count
    return tuple(p if _NUMERAL.fullmatch(p) else None for p in parts)


def _is_number(value: object, allowed: set[str]) -> bool:
    return (
        isinstance(value, sp.Expr)
        and {s.name for s in value.free_symbols} <= allowed
        and not value.has(sp.zoo, sp.nan, sp.oo, -sp.oo)
        and (bool(value.free_symbols) or bool(value.is_real))
    )


def _not_a_value(what: str, value: object, allowed: set[str], kind: str) -> ClaimsError:
    """The one-line refusal of a value that is not what the formula must state."""
    if isinstance(value, sp.Basic):
        unknown = sorted(s.name for s in value.free_symbols if s.name not in allowed)
        if unknown:
            may = f" (it may contain {', '.join(sorted(allowed))})" if allowed else ""
            return ClaimsError(
                f"{what}: {sp.sstr(value)} has the unknown symbol(s) {', '.join(unknown)}{may}"
            )
    return ClaimsError(f"{what}: {kind} must be a real number, got {sp.sstr(value)}")


def _same(a: object, b: object) -> bool:
    if isinstance(a, tuple) or isinstance(b, tuple):
        return (
            isinstance(a, tuple)
            and isinstance(b, tuple)
            and len(a) == len(b)
            and all(_same(x, y) for x, y in zip(a, b))
        )
    if isinstance(a, sp.Symbol) or isinstance(b, sp.Symbol):
        return a == b
    return sp.simplify(sp.sympify(a) - sp.sympify(b)) == 0


def _name(expr: sp.Basic) -> str:
    return sp.sstr(expr)


def _entries(value: sp.Basic) -> tuple | None:
    if isinstance(value, sp.MatrixBase):
        return tuple(value)
    if isinstance(value, sp.Tuple | tuple):
        return tuple(value)
    return None


def _value_of(
    registered: sp.Basic, given: sp.Basic, what: str, given_text: str
) -> tuple[object, object]:
    """The values of two parsed formulas of the same form, registered first."""
    if isinstance(registered, sp.Equality | Approximately):
        mark = r"\approx" if isinstance(registered, Approximately) else "="
        if not isinstance(given, type(registered)):
            raise ClaimsError(f"{what}: must be '{_name(registered.lhs)} {mark} value'")
        name = _name(registered.lhs)
        if _name(given.lhs) == name:
            return registered.rhs, given.rhs
        if isinstance(given, sp.Equality) and _name(given.rhs) == name:
            return registered.rhs, given.lhs
        raise ClaimsError(f"{what}: must state {name}, got {_name(given.lhs)}")
    if isinstance(registered, sp.Contains):
        if not isinstance(given, sp.Contains):
            raise ClaimsError(
                f"{what}: must be a membership '{_name(registered.args[0])} in [a, b]'"
            )
        if _name(given.args[0]) != _name(registered.args[0]):
            raise ClaimsError(
                f"{what}: must state {_name(registered.args[0])}, got {_name(given.args[0])}"
            )
        interval = given.args[1]
        if not isinstance(interval, sp.Interval):
            raise ClaimsError(f"{what}: the interval of {given_text} is empty or a single point")
        return registered.args[1], interval
    if isinstance(registered, PlusMinus):
        if not isinstance(given, PlusMinus):
            raise ClaimsError(f"{what}: must be a bound '\\pm value'")
        return registered.args[0], given.args[0]
    if isinstance(registered, sp.Symbol):
        if given != registered:
            raise ClaimsError(
                f"{what}: {_name(registered)} names the quantity the claim varies; "
                f"it cannot be replaced by {_name(given)}"
            )
        return registered, given
    if isinstance(given, sp.core.relational.Relational | sp.logic.boolalg.Boolean):
        raise ClaimsError(f"{what}: must be a value, got a relation")
    return registered, given


def _interval_ends(interval: sp.Interval) -> tuple:
    return (interval.start, interval.end)


_SI = re.compile(r"\\SI\{([^{}]*)\}\{([^{}]*)\}")


def _in_units(
    registered: sp.Expr, given: sp.Expr, registered_text: str, given_text: str, what: str
) -> tuple[object, object, str | None] | None:
    """A quantity given in the registered formula's unit: ``(registered, given, numeral)``.

    ``\\SI{0.01}{\\milli\\metre}`` against a registered ``\\SI{10}{\\micro\\metre}``
    is 10 (micrometres); ``None`` if the registered formula has no unit.
    """
    from sympy.physics import units

    if not registered.atoms(units.Quantity):
        if given.atoms(units.Quantity):
            raise ClaimsError(f"{what}: must be a number without a unit")
        return None
    ratio = sp.simplify(given / registered)
    if ratio.atoms(units.Quantity) or not given.atoms(units.Quantity):
        raise ClaimsError(
            f"{what}: must be a quantity of the dimension of {registered_text} (got {given_text})"
        )
    reg_si = _SI.search(registered_text.replace(" ", ""))
    if reg_si is None:
        raise ClaimsError(f"{what}: the registered quantity is not written \\SI{{value}}{{unit}}")
    magnitude = parse_printed(reg_si.group(1))
    giv_si = _SI.search(given_text.replace(" ", ""))
    same_unit = giv_si is not None and giv_si.group(2) == reg_si.group(2)
    numeral = giv_si.group(1) if same_unit and _NUMERAL.fullmatch(giv_si.group(1)) else None
    return magnitude, sp.nsimplify(ratio * magnitude), numeral


def read_like(
    registered_text: str,
    given_text: str,
    notation: Notation | None = None,
    *,
    what: str = "printed formula",
    symbols: Sequence[str] = (),
) -> tuple[object, object, tuple[str | None, ...]]:
    """The value of ``given_text`` read in the form of ``registered_text``, and the registered one.

    Returns ``(registered value, given value, printed numerals of the given value)``.
    ``symbols`` are the names of the symbols a value may contain (``t_star`` in a
    horizon ``t\\in[0,3\\pi+2t^{\\star}]``).

    Raises
    ------
    ClaimsError
        If ``given_text`` does not parse, has another form than the registered
        formula (another left-hand side, a relation for a value, an interval for an
        equation), a value with unknown symbols or another physical dimension, an
        empty interval, or entries of another number.
    """
    try:
        registered = parse_printed(registered_text, notation)
    except LatexParseError as exc:
        raise ClaimsError(f"{what}: the registered formula does not parse ({exc})") from None
    try:
        given = parse_printed(given_text, notation)
    except LatexParseError as exc:
        raise ClaimsError(f"{what}: {str(exc).splitlines()[0]}") from None
    reg, giv = _value_of(registered, given, what, given_text)
    allowed = set(symbols)
    if isinstance(reg, sp.Interval):
        ends = _interval_ends(giv)
        if (reg.left_open, reg.right_open) != (giv.left_open, giv.right_open):
            raise ClaimsError(f"{what}: must be an interval of the form {sp.sstr(reg)}")
        for end in ends:
            if not _is_number(end, allowed):
                raise _not_a_value(what, end, allowed, "an end of the interval")
        return _interval_ends(reg), ends, _entry_numerals(given_text, 2)
    if isinstance(reg, sp.Symbol):
        return reg, giv, ()
    reg_entries, giv_entries = _entries(reg), _entries(giv)
    if reg_entries is not None:
        if giv_entries is None or len(giv_entries) != len(reg_entries):
            raise ClaimsError(
                f"{what}: must have {len(reg_entries)} entries like {registered_text}"
            )
        if isinstance(reg, sp.MatrixBase) and (
            not isinstance(giv, sp.MatrixBase) or giv.shape != reg.shape
        ):
            raise ClaimsError(
                f"{what}: must be a {reg.rows}x{reg.cols} vector like the printed one"
            )
        for entry in giv_entries:
            if not _is_number(entry, allowed):
                raise _not_a_value(what, entry, allowed, "every entry")
        numerals = _entry_numerals(given_text, len(giv_entries))
        return tuple(reg_entries), tuple(giv_entries), numerals
    if giv_entries is not None:
        raise ClaimsError(f"{what}: must be a single value, got {len(giv_entries)} entries")
    quantity = _in_units(sp.sympify(reg), sp.sympify(giv), registered_text, given_text, what)
    if quantity is not None:
        reg, giv, numeral = quantity
        numerals: tuple[str | None, ...] = (numeral,)
    else:
        numerals = _entry_numerals(given_text, 1)
    if not _is_number(giv, allowed):
        raise _not_a_value(what, giv, allowed, "the value")
    return reg, giv, numerals


#: a form of printed formula: the setting's key and a formula of that form
Form = tuple[str, str]


def _classified(
    text: str,
    forms: Sequence[Form],
    notation: Notation | None,
    symbols: Mapping[str, Sequence[str]],
    what: str,
) -> tuple[str, str, object, tuple[str | None, ...]]:
    """The first form ``text`` reads as: ``(key, template, value, numerals)``."""
    for key, template in forms:
        try:
            _, value, numerals = read_like(
                template, text, notation, what=what, symbols=symbols.get(key, ())
            )
        except ClaimsError:
            continue
        return key, template, value, numerals
    kinds = ", ".join(dict.fromkeys(key for key, _ in forms))
    raise ClaimsError(f"{what}: {text} states none of the claim's settings ({kinds})")


def read_by_form(
    claim_id: str,
    printed: Sequence[str],
    forms: Sequence[Form],
    notation: Notation | None = None,
    *,
    symbols: Mapping[str, Sequence[str]] | None = None,
) -> PrintedSettings:
    """Every formula of ``printed`` read as the first of ``forms`` it has the form of.

    Used where a check is given some of its formulas (a declared range restricted
    to one printed horizon); the settings are in the order given and none is marked
    changed.  A formula of none of the forms is refused, never dropped.
    """
    symbols = dict(symbols or {})
    read = []
    for k, text in enumerate(printed, 1):
        key, _, value, numerals = _classified(
            text, forms, notation, symbols, f"{claim_id}: formula {k}"
        )
        read.append(Setting(key, text, value, tuple(numerals)))
    return PrintedSettings(claim_id, tuple(read))


def read_settings(
    claim_id: str,
    registered: Sequence[str],
    printed: Sequence[str],
    forms: Sequence[Form],
    notation: Notation | None = None,
    *,
    fixed: Mapping[str, str] | None = None,
    symbols: Mapping[str, Sequence[str]] | None = None,
) -> PrintedSettings:
    """Every printed formula read in the form of the registered formula at its position.

    Parameters
    ----------
    claim_id : str
    registered : sequence of str
        The claim's registered formulas; the setting each states is the first of
        ``forms`` it has the form of.
    printed : sequence of str
        The formulas given (the registered ones, or ``--printed`` replacements).
    forms : sequence of (key, formula)
        The forms of the claim's settings, e.g. ``("horizon", r"t\\in[0,1]")``.
    notation : Notation, optional
    fixed : mapping key -> reason
        Settings the claim cannot change (it is about one fixed experiment); a
        changed value is refused with the reason.
    symbols : mapping key -> names
        Names of the symbols a setting's value may contain.

    Raises
    ------
    ClaimsError
        One line naming the formula: see :func:`read_like`, or a changed fixed setting.
    """
    if len(printed) != len(registered):
        raise ClaimsError(
            f"{claim_id}: expects {len(registered)} printed formula(s), got {len(printed)}"
        )
    fixed = dict(fixed or {})
    symbols = dict(symbols or {})
    read = []
    for k, (reg_text, text) in enumerate(zip(registered, printed, strict=True), 1):
        key, _, _, _ = _classified(
            reg_text, forms, notation, symbols, f"{claim_id}: registered formula {k}"
        )
        what = f"{claim_id}: formula {k} ({key})"
        reg, value, numerals = read_like(
            reg_text, text, notation, what=what, symbols=symbols.get(key, ())
        )
        changed = not _same(reg, value)
        if changed and key in fixed:
            raise ClaimsError(f"{what} cannot be changed: {fixed[key]}")
        read.append(Setting(key, text, value, tuple(numerals), changed))
    return PrintedSettings(claim_id, tuple(read))
