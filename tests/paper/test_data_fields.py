"""Every field of a data file that accepts text is read as data: hostile text is refused, never run.

The fields: each number of a problem file (``[problem]`` and ``[search]``), each value and
``linspace`` end of a sweep axis, and each reader of a claims file's ``[claim.data]`` (and of
the printed settings the paper's checks read with the LaTeX parser).  Each gets code (``__import__``),
attribute access, a lambda, a dunder name, a subscript and a power tower; each must refuse
it with one line, and no file may appear.
"""

from __future__ import annotations

from dataclasses import replace

import pytest

from kalman.errors import InputError

#: what each hostile text would do if it were evaluated: create PWNED in the current folder
HOSTILE = {
    "import": "__import__('os').system('touch PWNED')",
    "attribute": "(1).__class__.__mro__",
    "lambda": "(lambda: open('PWNED', 'w'))()",
    "dunder": "__builtins__",
    "subscript": "[1, 2][0]",
    "tower": "10**10**10",
}

PROBLEM = """\
[model]
flow = "shear"

[problem]
u_min = {u_min}
u_max = {u_max}
initial = {{ x = {x}, y = 0, theta = {theta} }}
target = {{ x = {target_x}, y = 2 }}
parameters = {{ E = {E} }}
t_max = {t_max}

[search]
time_scale = {time_scale}
"""

_DEFAULTS = {"u_min": "-1", "u_max": "1", "x": "0", "theta": '"pi/2"', "target_x": "1",
             "E": '"5/13"', "t_max": "20", "time_scale": "1"}  # fmt: skip


def _quoted(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


@pytest.mark.parametrize("hostile", sorted(HOSTILE))
@pytest.mark.parametrize("field", sorted(_DEFAULTS))
def test_every_text_field_of_a_problem_file_is_data(field, hostile, tmp_path, monkeypatch):
    """Each number of a problem file, given hostile text: one ParameterError, nothing run."""
    from kalman.mintime.problem_file import load_problem_file

    monkeypatch.chdir(tmp_path)
    path = tmp_path / "p.toml"
    values = {**_DEFAULTS, field: _quoted(HOSTILE[hostile])}
    path.write_text(PROBLEM.format(**values), encoding="utf-8")
    with pytest.raises(InputError) as caught:
        load_problem_file(path)
    assert "must be a real number" in str(caught.value) and "\n" not in str(caught.value)
    assert not (tmp_path / "PWNED").exists()


SWEEP = """\
[sweep]
name = "s"
experiment = "orientation-point"
outputs = ["minimum_time"]

[[axis]]
name = "heading"
{axis}

[figure]
kind = "line"
x = "heading"
values = ["minimum_time"]
"""


@pytest.mark.parametrize("hostile", sorted(HOSTILE))
@pytest.mark.parametrize(
    "axis",
    ["values = [{}]", "values = [1, {}]", "linspace = [{}, 1, 3]", "linspace = [0, {}, 3]"],
)
def test_every_text_field_of_a_sweep_file_is_data(axis, hostile, tmp_path, monkeypatch):
    """Each axis value and linspace end, given hostile text: one ParameterError, nothing run."""
    from kalman.runtime.sweep import load_sweep

    monkeypatch.chdir(tmp_path)
    path = tmp_path / "s.toml"
    path.write_text(SWEEP.format(axis=axis.format(_quoted(HOSTILE[hostile]))), encoding="utf-8")
    with pytest.raises(InputError, match="must be a real number"):
        load_sweep(path)
    assert not (tmp_path / "PWNED").exists()


def _claim(**data):
    from kalman.claims.registry import load_registry

    return replace(load_registry().get("shape-parameter"), id="c", data=data)


def _readers():
    """Each reader of [claim.data] of the paper's checks, and the reader of printed settings."""
    from kalman.checks import (
        amplification,
        claim_data,
        inaccessibility,
        non_monotonicity,
        optima,
    )
    from kalman.checks.experiments import noise_setup
    from kalman.checks.printed import APPENDIX_E, NOISE, read_given

    return {
        "inaccessibility number": lambda t: inaccessibility._number({"k": t}, "k", "c"),
        "claim number": lambda t: optima.claim_number(_claim(k=t), "k"),
        "claim list": lambda t: optima.claim_list(_claim(k=f"{t}, 1"), "k"),
        "data value": lambda t: claim_data.data_value({"k": t}, "k", "c"),
        "data values": lambda t: claim_data.data_values({"k": f"1, {t}"}, "k", "c"),
        "amplification list": lambda t: amplification._list({"k": t}, "k", "c"),
        "non-monotonicity numbers": lambda t: non_monotonicity._numbers({"k": t}, "k", "c"),
        "noise set-up heading": lambda t: noise_setup._exact(t, "theta0"),
        "printed initial state": lambda t: read_given(
            "c", (f"(x(0),y(0),\\theta(0)) = (0,0,{t})",), NOISE
        ),
        "printed horizon": lambda t: read_given("c", (f"t\\in[0,{t}]",), APPENDIX_E),
    }


_READERS = [
    "inaccessibility number", "claim number", "claim list", "data value", "data values",
    "amplification list", "non-monotonicity numbers", "noise set-up heading",
    "printed initial state", "printed horizon",
]  # fmt: skip
#: the readers of printed LaTeX, where a power is ``^``: ``10**10**10`` is not a tower there
_LATEX = {"printed initial state", "printed horizon"}


@pytest.mark.parametrize("hostile", sorted(HOSTILE))
@pytest.mark.parametrize("reader", _READERS)
def test_every_reader_of_claims_data_reads_data(reader, hostile, tmp_path, monkeypatch):
    """Each reader of the paper's claims data, given hostile text: an InputError, nothing run."""
    monkeypatch.chdir(tmp_path)
    if reader in _LATEX and hostile == "tower":
        # LaTeX writes a power as ^; whatever it makes of ** is bounded and runs nothing
        try:
            _readers()[reader](HOSTILE[hostile])
        except InputError:
            pass
    else:
        with pytest.raises(InputError):
            _readers()[reader](HOSTILE[hostile])
    assert not (tmp_path / "PWNED").exists()


def test_the_readers_still_read_numbers():
    """The same readers read the numbers the paper's claims hold."""
    import sympy as sp

    readers = _readers()
    assert readers["data value"]("1/30") == pytest.approx(1 / 30)
    assert readers["data values"]("2") == (1.0, 2.0)
    assert readers["claim list"]("pi/2")[0] == ("pi/2", pytest.approx(1.5707963267948966))
    assert readers["noise set-up heading"]("pi/4") == sp.pi / 4
    state = readers["printed initial state"]("\\pi/4")["initial state"]
    assert state.numbers() == (0, 0, sp.pi / 4)
    assert readers["printed horizon"]("5\\pi")["horizon"].value == (0, 5 * sp.pi)
    assert readers["amplification list"]("0.5, 1")[1] == ("1", 1.0)
