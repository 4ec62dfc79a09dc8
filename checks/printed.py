r"""The settings the paper's numerical claims print, and how each check reads them.

Every printed formula of a numerical claim is a setting of its experiment or a
value it reports (:mod:`kalman.claims.settings`).  The forms below say which
setting a formula states; :func:`settings_reader` makes the reader a check
registers (``@check(..., reader=...)``), so that ``kalman check --printed``
refuses a formula of another form, a value that is not a number or a setting the
claim cannot change in one line, before any work, and :func:`read` is what the
check itself calls.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

from kalman.claims.registry import Claim
from kalman.claims.settings import Form, PrintedSettings, read_by_form, read_settings

from .notation import NOTATION

__all__ = [
    "APPENDIX_E",
    "CLOUDS",
    "COMMAND_LAW",
    "FIGURE3",
    "INACCESSIBILITY",
    "NOISE",
    "ORIENTATION",
    "RESPONSE",
    "SYMBOLS",
    "UNITS",
    "read",
    "read_given",
    "settings_reader",
]

#: Appendix E and Section 4.2: the initial state, t*, the horizons, the shapes, the 30 degrees
APPENDIX_E: tuple[Form, ...] = (
    ("initial state", r"(x(0),y(0),\theta(0)) = (0,0,0)"),
    ("t*", r"t^{\star}=0"),
    ("horizon", r"t\in[0,1]"),
    ("shape", r"r=1"),
    ("heading offset", r"\SI{1}{\degree}"),
)
#: Section 4.1 (fig:care_needed): the tailored shape, the range of shapes, target, bounds, level
FIGURE3: tuple[Form, ...] = (
    ("tailored shape", r"r=1"),
    ("shapes", r"r\in[1,2]"),
    ("target", r"(x,y)=(1,2)"),
    ("lower bound", r"u_{\text{min}}=-1"),
    ("upper bound", r"u_{\text{max}}=1"),
    ("crossing level", r"y\approx1"),
)
#: Appendix D (fig:orientation): target, initial heading, the varied final heading, the bound
ORIENTATION: tuple[Form, ...] = (
    ("target", r"(x,y)=(1,2)"),
    ("final heading", r"\theta_{\mathrm{f}}"),
    ("initial heading", r"\pi/2"),
    ("bound", r"\pm\SI{1}{\per\second}"),
)
#: Section 3 (bangarc): the command law
COMMAND_LAW: tuple[Form, ...] = (
    (
        "command law",
        r"u(t) = \left \{ \begin{array}{l l} u_{\text{min}} & \text{if } H_1 < 0, \\ "
        r"u_{\text{max}} & \text{if } H_1 > 0, \\ 0 & \text{if } H_1 = 0. \end{array} \right.",
    ),
)
#: Section 3 and Appendix C (fig:controllability): the random control, initial states, shear
CLOUDS: tuple[Form, ...] = (
    ("control", r"u(t)=\bar{u}"),
    ("initial state", r"\vec{z}(0) = [0,0,0]^T"),
    ("initial state", r"[0,0,0]^T"),
    ("reference shear", r"\bar{u}=1"),
)
#: Section 3 (fig:controllability d, e): the initial states
INACCESSIBILITY: tuple[Form, ...] = (
    ("initial state", r"\vec{z}(0) = [0,0,0]^T"),
    ("initial state", r"[0,0,0]^T"),
)
#: Appendix A (fig:leish): shape, length and speed scales, shear bound, response times
RESPONSE: tuple[Form, ...] = (
    ("shape", r"r=1"),
    ("body length", r"\SI{1}{\micro\metre}"),
    ("speed", r"\SI{1}{\micro\metre\per\second}"),
    ("shear bound", r"\SI{1}{\per\second}"),
    ("response time", r"\SI{1}{\milli\second}"),
)
#: Section 4.3 (fig:amplification): shape, initial state, horizon, the printed amplification
NOISE: tuple[Form, ...] = (
    ("shape", r"r=1"),
    ("initial state", r"(x(0),y(0),\theta(0)) = (0,0,0)"),
    ("horizon", r"t\in[0,1]"),
    ("amplification", r"1\%"),
)
#: Appendix B and D: the major axis, the focal range, the control bound
UNITS: tuple[Form, ...] = (
    ("major axis", r"\vec{x}(\xi) = \vec{x}_c + \xi \vec{d}"),
    ("focal range", r"\xi \in[-e,e]"),
    ("bound", r"\pm\SI{1}{\per\second}"),
)

#: the symbols a setting's value may contain, by key
SYMBOLS: Mapping[str, tuple[str, ...]] = {
    "horizon": ("t_star",),
    "command law": ("u_min", "u_max", "H_1"),
    "control": ("u_bar", "u_1", "u_2", "omega_1", "omega_2", "phi_1", "phi_2", "t"),
    "major axis": ("x_c", "xi", "d_vec"),
    "focal range": ("e",),
}


def read(
    claim: Claim,
    printed: Sequence[str],
    forms: Sequence[Form],
    fixed: Mapping[str, str] | None = None,
) -> PrintedSettings:
    """The claim's printed formulas ``printed`` read at their registered positions."""
    return read_settings(
        claim.id, claim.printed_latex, printed, forms, NOTATION, fixed=fixed, symbols=SYMBOLS
    )


def read_given(claim_id: str, printed: Sequence[str], forms: Sequence[Form]) -> PrintedSettings:
    """Some of a claim's formulas (a declared range restricted), each read by its form."""
    return read_by_form(claim_id, printed, forms, NOTATION, symbols=SYMBOLS)


def settings_reader(
    forms: Sequence[Form], fixed: Mapping[str, str] | None = None
) -> Callable[[Claim, tuple[str, ...]], PrintedSettings]:
    """The reader a check registers: :func:`read` with these forms and fixed settings."""
    return lambda claim, printed: read(claim, printed, forms, fixed)
