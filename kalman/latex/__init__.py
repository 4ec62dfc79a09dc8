r"""LaTeX in and out: the paper's printed formulas as SymPy, and SymPy as LaTeX.

Two directions, both exact.

* :func:`parse_printed` reads a formula as a paper prints it, e.g. a Kalman
  determinant ``\Delta`` or a switching function ``H_1 = p . f_1``, and
  returns a SymPy expression over the library's own symbols (assumptions
  included), chosen by a :class:`Notation`.
* :func:`to_latex` prints a derived expression so that it parses back, with
  :func:`parse_printed` and with SymPy's own parser
  (``sympy.parsing.latex.parse_latex(..., backend="lark")``, see
  :func:`parse_with_sympy`), to an expression equal to the original;
  :func:`round_trip` checks this.

Why a parser of our own
-----------------------
SymPy's Lark grammar reads the argument of ``\cos`` as the whole rest of the
expression and keeps every reading, so ``\cos \theta + u y`` comes back as an
unresolved ambiguity (``cos(theta + u*y)`` or ``cos(theta) + u*y``); it also
rejects ``x^{2} y`` and ``(a + b) \cos c``, and also reads ``\left(`` as
``\le ft(``.  The paper's formulas are full of exactly these forms.  So
:func:`parse_printed` runs a tokenising pre-pass and then a small
recursive-descent parser with the paper's conventions (below), which either
returns the exact expression or raises :class:`LatexParseError`; it never
guesses between two readings.  :func:`to_latex` prints in the restricted form
SymPy's parser does read unambiguously (explicit ``\cdot``, every function
call wrapped in braces), so both parsers can check every export.

The pre-pass
------------
A single regular expression (``_TOKEN_RE``) cuts the text into tokens; in the
same pass it

* drops spacing (``\,``, ``\!``, ``\;``, ``\:``, ``\quad``, ``~``,
  ``\displaystyle``, ``\limits``) and the sizing prefixes ``\left``,
  ``\right``, ``\big`` ... (``\left.`` and ``\right.`` vanish entirely), so
  ``\left \{ ... \right \}`` and ``\left [ ... \right ]`` are plain groups;
* reads ``\intd`` (the paper's macro), ``\mathrm{d}`` and ``\text{d}`` as the
  differential of an integral;
* reads ``\{``/``\lbrace`` and ``\}``/``\rbrace`` as grouping braces and
  ``\vert``/``\lvert``/``\rvert`` as ``|``;
* splits a digit run after ``_`` or ``^`` as TeX does (``x^23`` is
  ``x^{2} 3``, which the parser then refuses for want of a ``\cdot``).

Then trailing punctuation (``,``, ``.``, ``;``, ``\\``) is dropped, a
single-token argument of ``_``, ``^`` or an accent is braced (``\bar\theta_0``
becomes ``\bar{\theta}_{0}``), every notation token is replaced by a
placeholder token carrying the notation's Symbol (longest match first, on
whole tokens), and alignment ``&`` outside a matrix is dropped.

Conventions of the parser
-------------------------
* ``\cos 2 \theta`` is ``cos(2 theta)``: an unbraced argument is an optional
  number followed by one symbol (with its own superscript, if any), so
  ``\cos \theta + u y`` is ``cos(theta) + u y`` and ``\cos \bar{\theta}_0
  (E - 1)`` is ``cos(theta_bar_0) (E - 1)``; a symbol or number right after
  such an argument (``\cos \theta y``, ``\sin \pi t``, ``\cos 2 \cdot
  \theta``) is refused as ambiguous.  ``\cos(...)`` and ``\cos{...}`` take
  the group; ``\cos^2 \theta`` is ``cos(theta)^2``.
* Adjacent factors multiply.  A factor that starts with a number needs an
  explicit ``\cdot`` (``x 2`` is refused), and ``a / b c`` is refused as
  ambiguous: write ``\frac{a}{b c}`` or ``(a / b) c``.
* A notation symbol applied to the time token, ``u(t)``, is that symbol;
  applied to any other single token (``y(0)``) it is refused as ambiguous.
* ``[a, b, c]`` is a row matrix and ``[a, b, c]^T`` a column; ``^T``,
  ``^\top`` and ``^\intercal`` transpose a matrix; ``\begin{matrix}``,
  ``pmatrix``, ``bmatrix`` and ``array`` give matrices.
* Decimal numbers are read as exact rationals (``0.5`` is ``1/2``); ``\%`` is the
  factor ``1/100`` (``65\%`` is ``13/20``).
* ``=``, ``\neq``, ``<``, ``>``, ``\leq``, ``\geq`` (and ``\le``,
  ``\leqslant``...) and ``\approx`` give an unevaluated relation; a chain
  ``a = 0 = b`` is the conjunction of its links, ``t \in [a, b]`` a
  ``Contains`` of an interval.
* ``\{F, G\}`` is an unevaluated Poisson bracket, ``(a, b)`` a tuple,
  ``x(0)`` the value of ``x`` at time 0, ``\mathrm{d}X`` outside an integral the
  increment of ``X`` (stochastic equations), ``\pm a`` a plus-minus form
  (all in :mod:`kalman.latex.forms`); a case array
  ``\left\{\begin{array} v & \text{if } c \\ ... \end{array}\right.`` is a
  Piecewise; ``\SI{v}{units}`` is ``v`` times exact SI base units (siunitx's
  ``\minute`` and ``\hour`` as 60 and 3600 seconds).
* SymPy cancels as the formula is built (``\frac{u}{u}`` is 1);
  :func:`~kalman.latex.parser.parse_with_denominators` also returns every
  divisor the formula prints, so a caller can tell where it is undefined.
* Hostile input is refused in one line before any work: nesting deeper than
  :data:`~kalman.latex.parser.MAX_NESTING` levels, powers of numbers of more
  than :data:`~kalman.latex.parser.MAX_POWER_BITS` bits (``10^{10^{10}}``).
* ``\int_{a}^{b} f \intd\xi`` is an unevaluated :class:`sympy.Integral`.

SymPy's parser, for checking exports
------------------------------------
:func:`parse_with_sympy` runs the same pre-pass, writes each notation symbol
(and ``\pi``) as a placeholder SymPy's grammar reads as one symbol
(``Q_{aa}``, ``Q_{ab}``...), calls ``parse_latex(..., backend="lark")`` and
maps the placeholders back to the notation's Symbols.

Limits
------
Operator formulas (Faxén integrals of ``\nabla`` terms, cross products,
abstract ``f(z, u)``) are refused, not approximated.  The
imaginary unit is not read.  A Float prints as a decimal and parses back as
the exact rational of that decimal.  SymPy's grammar also reads ``\cosh`` as
``\cos h``, so hyperbolic functions round-trip through :func:`parse_printed`
only (:attr:`RoundTrip.via_sympy` is then ``False``).
"""
