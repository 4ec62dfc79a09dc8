"""The claims registry: a paper's claims as data, the checks that decide them, and verdicts.

A claim is a record (stable ``id``, location in the paper, kind, the statement
as printed in LaTeX, added assumptions, the name of its check) read from a
TOML file; a check is a Python function registered with :func:`check` that
returns an :class:`Outcome`.  The paper's own claims ship in
:mod:`kalman.checks`; another paper's claims are a folder with TOML files and
check modules (see ``docs/claims.md``), loaded without changing the library.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import pkgutil
import random
import sys
import tomllib
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from enum import StrEnum
from importlib import resources
from pathlib import Path
from typing import Any

import mpmath
import sympy as sp

from kalman.errors import ClaimsError
from kalman.systems.canonical import canonical, is_zero

__all__ = [
    "Claim",
    "ClaimKind",
    "Outcome",
    "Registry",
    "Verdict",
    "Witness",
    "check",
    "compare_identity",
    "find_witness",
    "register_sampling",
    "load_registry",
    "read_printed",
]

#: significant digits of every witness value
WITNESS_DIGITS = 32


class Verdict(StrEnum):
    """The verdict on a claim."""

    CONFIRMED = "confirmed"
    CONFIRMED_UP_TO_CONVENTION = "confirmed-up-to-convention"
    REFUTED = "refuted"
    EVIDENCE = "evidence"
    INCONCLUSIVE = "inconclusive"


class ClaimKind(StrEnum):
    """What sort of statement a claim is."""

    IDENTITY = "identity"
    ZERO_SET = "zero-set"
    SIGN = "sign"
    NUMERICAL = "numerical"
    QUALITATIVE = "qualitative"


@dataclass(frozen=True)
class Claim:
    """One claim of a paper, as registered.

    Attributes
    ----------
    id : str
        Stable identifier (``kalman-det-full``).
    location : str
        Section, equation label or figure.
    kind : ClaimKind
    statement : str
        One-line summary in our words.
    printed_latex : tuple of str
        The formulas exactly as the paper prints them (may be empty).
    assumptions : tuple of str
        Assumptions the check adds, stated in the report.
    check : str
        Name of the registered check function.
    budget_seconds : float
        Time budget; past it the verdict is ``inconclusive``.
    source : str
        The claims file the record came from.
    notation : Notation, optional
        The notation of the paper the claim comes from (prints its derived
        formula in the report).
    data : Mapping[str, object]
        Numbers the paper states (values, tolerances, parameters) for the check.
    quantities : tuple of tuple of str
        For each printed formula, the notation tokens of the quantities it is
        about (``("\\Delta",)``); empty where the paper names none.  A formula
        registered as a value may be given as ``Q = value`` with the first
        token as ``Q``; a relation must depend on one of them
        (:mod:`kalman.claims.statements`).
    at : tuple of str
        The claim's point, as printed equations ``symbol = value``
        (``\\bar{u}=0``): where its formulas are evaluated, so where they must
        be defined.
    """

    id: str
    location: str
    kind: ClaimKind
    statement: str
    printed_latex: tuple[str, ...]
    assumptions: tuple[str, ...]
    check: str
    budget_seconds: float = 60.0
    source: str = ""
    data: Mapping[str, object] = field(default_factory=dict)
    notation: Any = field(default=None, compare=False, repr=False)
    quantities: tuple[tuple[str, ...], ...] = ()
    at: tuple[str, ...] = ()


@dataclass(frozen=True)
class Witness:
    """A point where printed and derived differ, values to ``WITNESS_DIGITS`` digits."""

    point: Mapping[str, str]
    printed: str
    derived: str


@dataclass(frozen=True)
class Outcome:
    """What a check found.

    Attributes
    ----------
    verdict : Verdict
    method : str
        How it was decided (e.g. "CAS: multiple-angle normal form of printed - derived").
    reason : str
        One line for the terminal table.
    derived : sympy expression, matrix, or None
        The derived counterpart of the printed statement, in canonical form.
    symbols : Mapping[str, str]
        Meaning of every free symbol of ``derived``.
    witness : Witness or None
        For ``refuted`` identities.
    assumptions : tuple of str
        Assumptions added by the check itself (beyond the registered ones).
    details : Mapping[str, object]
        Numbers and notes (strings, numbers, lists of them) for the report.
    conclusion : str
        Whether the paper's conclusion survives a correction.
    """

    verdict: Verdict
    method: str
    reason: str
    derived: object = None
    symbols: Mapping[str, str] = field(default_factory=dict)
    witness: Witness | None = None
    assumptions: tuple[str, ...] = ()
    details: Mapping[str, object] = field(default_factory=dict)
    conclusion: str = ""


CheckFunction = Callable[[Claim, tuple[str, ...]], Outcome]
#: reads a claim's printed formulas before any work, raising a one-line error if it cannot
PrintedReader = Callable[[Claim, tuple[str, ...]], object]

_CHECKS: dict[str, CheckFunction] = {}
_READERS: dict[str, PrintedReader] = {}


def check(
    name: str, *, reader: PrintedReader | None = None
) -> Callable[[CheckFunction], CheckFunction]:
    """Register ``function(claim, printed_latex) -> Outcome`` under ``name``.

    ``reader(claim, printed_latex)``, if given, reads the printed formulas the way
    the check will (its settings, their form) and raises a
    :class:`~kalman.errors.ClaimsError` for formulas the check cannot use;
    :func:`read_printed` runs it, so that ``kalman check --printed`` refuses them
    in one line before any work.
    """
    if reader is not None:
        _READERS[name] = reader

    def register(function: CheckFunction) -> CheckFunction:
        if name in _CHECKS and _CHECKS[name] is not function:
            existing = _CHECKS[name]
            if (existing.__module__, existing.__qualname__) != (
                function.__module__,
                function.__qualname__,
            ):
                raise ClaimsError(f"check: {name!r} is registered twice")
        _CHECKS[name] = function
        return function

    return register


def read_printed(claim: Claim, printed: tuple[str, ...]) -> None:
    """Run the reader registered with ``claim``'s check on ``printed`` (nothing without one).

    Raises
    ------
    ClaimsError
        The reader's one-line reason why the check cannot use ``printed``.
    """
    reader = _READERS.get(claim.check)
    if reader is not None:
        reader(claim, tuple(printed))


def registered_check(name: str) -> CheckFunction:
    """The check function registered as ``name``."""
    if name not in _CHECKS:
        raise ClaimsError(f"check: no check is registered as {name!r}")
    return _CHECKS[name]


def _claim_from_record(record: Mapping[str, object], source: str) -> Claim:
    required = ("id", "location", "kind", "statement", "check")
    missing = [k for k in required if k not in record]
    if missing:
        raise ClaimsError(f"{source}: claim {record.get('id', '?')!r} lacks {missing}")
    try:
        kind = ClaimKind(record["kind"])
    except ValueError:
        kinds = ", ".join(k.value for k in ClaimKind)
        raise ClaimsError(
            f"{source}: claim {record['id']!r} has kind {record['kind']!r}; use one of {kinds}"
        ) from None
    printed = record.get("printed_latex", ())
    if isinstance(printed, str):
        printed = (printed,)
    quantities = _quantities(record, len(printed), source)
    at = record.get("at", ())
    at = (at,) if isinstance(at, str) else at
    if not all(isinstance(a, str) for a in at):
        raise ClaimsError(f"{source}: claim {record['id']!r}: at must be printed equations")
    return Claim(
        id=str(record["id"]),
        location=str(record["location"]),
        kind=kind,
        statement=str(record["statement"]),
        printed_latex=tuple(" ".join(str(p).split()) for p in printed),
        assumptions=tuple(str(a) for a in record.get("assumptions", ())),
        check=str(record["check"]),
        budget_seconds=float(record.get("budget_seconds", 60.0)),
        source=source,
        data=dict(record.get("data", {})),
        quantities=quantities,
        at=tuple(" ".join(a.split()) for a in at),
    )


def _quantities(
    record: Mapping[str, object], count: int, source: str
) -> tuple[tuple[str, ...], ...]:
    """The ``quantities`` of a record: one token, or a list of them, per printed formula."""
    given = record.get("quantities", ())
    if not given:
        return ()
    if not isinstance(given, list) or len(given) != count:
        raise ClaimsError(
            f"{source}: claim {record['id']!r}: quantities needs one entry per printed formula "
            f"({count})"
        )
    entries = []
    for entry in given:
        tokens = [entry] if isinstance(entry, str) else entry
        if not (isinstance(tokens, list) and all(isinstance(t, str) for t in tokens)):
            raise ClaimsError(
                f"{source}: claim {record['id']!r}: a quantities entry is a token or a list of them"
            )
        entries.append(tuple(t for t in tokens if t.strip()))
    return tuple(entries)


@dataclass(frozen=True)
class Registry:
    """An ordered collection of claims whose checks are all registered."""

    claims: tuple[Claim, ...]

    def ids(self) -> tuple[str, ...]:
        """Claim ids in registry order."""
        return tuple(c.id for c in self.claims)

    def get(self, claim_id: str) -> Claim:
        """The claim with this id (a :class:`ClaimsError` if unknown)."""
        for c in self.claims:
            if c.id == claim_id:
                return c
        raise ClaimsError(f"claim: unknown id {claim_id!r} (see `kalman check --list`)")

    def select(self, ids: Sequence[str]) -> Registry:
        """The sub-registry of the given ids, in the order given."""
        return Registry(tuple(self.get(i) for i in ids))


def _parse_toml(text: str, source: str) -> list[Claim]:
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ClaimsError(f"{source}: not valid TOML ({exc})") from None
    return [_claim_from_record(r, source) for r in data.get("claim", [])]


def _import_folder(folder: Path) -> list[Claim]:
    claims = []
    for path in sorted(folder.glob("*.py")):
        digest = hashlib.sha256(str(path.resolve()).encode()).hexdigest()[:12]
        name = f"kalman_user_claims_{digest}_{path.stem}"
        spec = importlib.util.spec_from_file_location(name, path)
        if spec is None or spec.loader is None:
            raise ClaimsError(f"claims: cannot import {path.name}")
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        try:
            spec.loader.exec_module(module)
        except Exception as exc:  # a user's module: report, never a traceback
            raise ClaimsError(f"claims: importing {path.name} failed: {exc}") from None
    for path in sorted(folder.glob("*.toml")):
        claims += _parse_toml(path.read_text(encoding="utf-8"), path.name)
    return claims


def load_registry(
    folders: Iterable[str | Path] = (),
    *,
    include_default: bool = True,
    paper: Any = None,
) -> Registry:
    """Load a paper's claims and any user folders of claims.

    Parameters
    ----------
    folders : iterable of paths
        Folders holding ``*.toml`` claims files and the ``*.py`` modules that
        register their checks.
    include_default : bool
        Whether to include the claims of ``paper``.
    paper : Paper, optional
        The paper whose package holds the claims (default:
        :func:`kalman.claims.paper.default_paper`, the installed one).
    """
    claims: list[Claim] = []
    if include_default:
        from kalman.claims.paper import default_paper

        paper = default_paper() if paper is None else paper
    if include_default and paper is not None:
        package = importlib.import_module(paper.package)
        for info in sorted(pkgutil.iter_modules(package.__path__), key=lambda m: m.name):
            importlib.import_module(f"{paper.package}.{info.name}")
        files = sorted(
            (p for p in resources.files(paper.package).iterdir() if p.name.endswith(".toml")),
            key=lambda p: p.name,
        )
        for path in files:
            parsed = _parse_toml(path.read_text(encoding="utf-8"), path.name)
            claims += [replace(c, notation=paper.notation) for c in parsed]
    for folder in folders:
        folder = Path(folder)
        if not folder.is_dir():
            raise ClaimsError(f"claims: {folder.name or folder} is not a folder")
        claims += _import_folder(folder)
    seen: set[str] = set()
    for c in claims:
        if c.id in seen:
            raise ClaimsError(f"claims: id {c.id!r} is registered twice")
        seen.add(c.id)
        registered_check(c.check)
    return Registry(tuple(claims))


# -- the verdict machinery shared by the checks ---------------------------------------


def _sample_points(
    symbols: Sequence[sp.Symbol],
    count: int,
    seed: int,
    ranges: Mapping[sp.Symbol, tuple[sp.Expr, sp.Expr]],
) -> list[dict]:
    """Deterministic rational sample points, inside declared ranges and sign assumptions.

    A symbol with a declared range ``(lo, hi)`` is sampled strictly inside it;
    any other symbol takes a rational of either sign (positive only if its
    assumptions say so).
    """
    rng = random.Random(seed)
    points = []
    for _ in range(count):
        point = {}
        for s in symbols:
            value = sp.Rational(rng.randint(1, 997), rng.choice([97, 101, 103, 107, 109]))
            if s in ranges:
                lo, hi = ranges[s]
                value = lo + (hi - lo) * sp.Rational(rng.randint(1, 96), 97)
            elif not (s.is_positive or s.is_nonnegative) and rng.random() < 0.5:
                value = -value
            point[s] = value
        points.append(point)
    return points


def _evaluate(expr: sp.Expr, point: Mapping[sp.Symbol, sp.Expr]) -> mpmath.mpf:
    with mpmath.workdps(WITNESS_DIGITS + 10):
        value = sp.N(sp.sympify(expr).subs(point), WITNESS_DIGITS + 10)
        return mpmath.mpmathify(complex(value) if not value.is_real else value)


def _digits(value: object) -> str:
    return mpmath.nstr(mpmath.mpmathify(value), WITNESS_DIGITS, min_fixed=-1, max_fixed=-1)


#: what witness searches sample, as registered by client packages (:func:`register_sampling`)
_SAMPLING: dict[str, object] = {"ranges": {}, "seed": 0}


def register_sampling(
    ranges: Mapping[sp.Symbol, tuple[sp.Expr, sp.Expr]], seed: int | None = None
) -> None:
    """Declare the open intervals that witness searches draw ``symbols`` from, and their seed.

    A client package calls this when it loads, for the symbols of its models whose physical
    values are restricted (a shape parameter in ``(0, 1)``, say); symbols not declared are
    drawn by their sign assumptions only.
    """
    merged = dict(_SAMPLING["ranges"])
    merged.update(ranges)
    _SAMPLING["ranges"] = merged
    if seed is not None:
        _SAMPLING["seed"] = int(seed)


def find_witness(
    printed: sp.Expr,
    derived: sp.Expr,
    tries: int = 64,
    seed: int | None = None,
    ranges: Mapping[sp.Symbol, tuple[sp.Expr, sp.Expr]] | None = None,
) -> Witness | None:
    """A rational point where ``printed`` and ``derived`` differ, evaluated with mpmath.

    ``ranges`` maps symbols to the open interval their values are drawn from, and
    ``seed`` seeds the draws; both default to what the client packages registered with
    :func:`register_sampling` (no ranges and seed 0 when none did).
    """
    ranges = dict(_SAMPLING["ranges"]) if ranges is None else ranges
    seed = int(_SAMPLING["seed"]) if seed is None else seed
    symbols = sorted(
        sp.sympify(printed - derived).free_symbols | sp.sympify(derived).free_symbols,
        key=lambda s: s.name,
    )
    for point in _sample_points(symbols, tries, seed, ranges):
        p, d = _evaluate(printed, point), _evaluate(derived, point)
        scale = max(abs(p), abs(d), mpmath.mpf(1))
        if abs(p - d) > mpmath.mpf(10) ** (-WITNESS_DIGITS // 2) * scale:
            return Witness(
                point={s.name: str(v) for s, v in point.items()},
                printed=_digits(p),
                derived=_digits(d),
            )
    return None


def compare_identity(
    printed: sp.Expr,
    derived: sp.Expr,
    *,
    what: str,
    conventions: Mapping[str, Callable[[sp.Expr], sp.Expr]] | None = None,
    symbols: Mapping[str, str] | None = None,
    conclusion_if_refuted: str = "",
) -> Outcome:
    """Decide ``printed == derived`` exactly; try named conventions; else refute with a witness.

    Parameters
    ----------
    printed, derived : sympy expressions
    what : str
        Name of the quantity, for the one-line reason.
    conventions : mapping name -> function
        Each maps the derived expression to its form under that convention
        (e.g. ``{"opposite sign convention B_{k+1} = A B_k - dB_k/dt": lambda d: -d}``).
    """
    derived = canonical(derived)
    meanings = dict(symbols or {})
    if is_zero(printed - derived):
        return Outcome(
            Verdict.CONFIRMED,
            "CAS: the multiple-angle normal form of printed - derived is 0",
            f"{what}: printed equals derived exactly",
            derived,
            meanings,
        )
    for name, apply in (conventions or {}).items():
        if is_zero(printed - apply(derived)):
            return Outcome(
                Verdict.CONFIRMED_UP_TO_CONVENTION,
                "CAS: normal form of printed - (derived under the convention) is 0",
                f"{what}: equal under the convention: {name}",
                derived,
                meanings,
                details={"convention": name},
            )
    witness = find_witness(printed, derived)
    if witness is None:
        return Outcome(
            Verdict.INCONCLUSIVE,
            "CAS normal form non-zero, but no sample point separates the two",
            f"{what}: could not decide",
            derived,
            meanings,
        )
    return Outcome(
        Verdict.REFUTED,
        "CAS: normal form of printed - derived is non-zero; mpmath witness",
        f"{what}: printed differs from derived",
        derived,
        meanings,
        witness=witness,
        conclusion=conclusion_if_refuted,
    )
