"""Compiling a LaTeX document with ``pdflatex`` (``kalman latex --pdf``).

The document is compiled in a temporary folder, with
``-interaction=nonstopmode -halt-on-error``, from the folder of the ``.tex``
file so that relative figure paths resolve, until its cross-references settle:
pdflatex is run again as long as a run changes the ``.aux`` file (the labels,
and the contents' page numbers, which move once the contents page itself is
typeset), at most :data:`MAX_RUNS` times.  Only the PDF is copied back,
atomically, keeping the mode of the PDF it replaces, and only over a PDF that
kalman compiled (its Creator, set by the document's preamble, says so) or a new
one.  ``SOURCE_DATE_EPOCH`` is fixed so that the PDF carries no date of the run.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from pathlib import Path

from kalman.errors import LatexCompileError
from kalman.runtime.files import refuse_foreign, temporary_beside

__all__ = [
    "CREATOR",
    "MAX_RUNS",
    "compile_pdf",
    "is_compiled_document",
    "pdflatex_executable",
    "run_until_stable",
]

#: the PDF Creator the document's preamble sets (what shows that kalman compiled a PDF)
CREATOR = b"/Creator (kalman latex)"
#: the most pdflatex runs a document gets before its references are declared unsettled
MAX_RUNS = 5


def is_compiled_document(data: bytes) -> bool:
    """Whether ``data`` is a PDF compiled from a ``kalman latex`` document (its Creator)."""
    return data.startswith(b"%PDF") and CREATOR in data


def pdflatex_executable() -> str:
    """The path of ``pdflatex``, or a :class:`LatexCompileError` if it is not installed."""
    found = shutil.which("pdflatex")
    if found is None:
        raise LatexCompileError(
            "pdflatex: not found on PATH (install texlive-latex-base, -recommended and -extra)"
        )
    return found


def _first_error(log: Path) -> str:
    """The first ``!`` line of a TeX log, with the input line (``l.N``) that follows it."""
    if not log.is_file():
        return "no log written"
    lines = log.read_text(encoding="utf-8", errors="replace").splitlines()
    for k, line in enumerate(lines):
        if line.startswith("!"):
            where = next(
                (w.split(" ", 1)[0] for w in lines[k + 1 : k + 30] if w.startswith("l.")), ""
            )
            return f"{line.strip()} ({where.replace('l.', 'line ')})" if where else line.strip()
    return "no '!' line in the log"


def _aux_state(folder: Path, stem: str) -> bytes:
    """The files a run rereads (``.aux``, ``.toc``), as one byte string."""
    return b"\0".join(
        (folder / f"{stem}{suffix}").read_bytes() if (folder / f"{stem}{suffix}").is_file() else b""
        for suffix in (".aux", ".toc")
    )


def run_until_stable(tex: Path, folder: Path, timeout: float = 300.0) -> int:
    """Run pdflatex on ``tex`` into ``folder`` until a run leaves the ``.aux`` unchanged.

    Returns the number of runs.  Raises :class:`LatexCompileError` on an
    error, a timeout, or references still moving after :data:`MAX_RUNS` runs.
    """
    executable = pdflatex_executable()
    env = {**os.environ, "SOURCE_DATE_EPOCH": "0", "FORCE_SOURCE_DATE": "1"}
    command = [
        executable,
        "-interaction=nonstopmode",
        "-halt-on-error",
        "-no-shell-escape",
        f"-output-directory={folder}",
        tex.name,
    ]
    before = _aux_state(folder, tex.stem)
    for runs in range(1, MAX_RUNS + 1):
        try:
            run = subprocess.run(
                command,
                cwd=tex.parent,
                env=env,
                stdin=subprocess.DEVNULL,
                stdout=subprocess.PIPE,
                stderr=subprocess.STDOUT,
                timeout=timeout,
                check=False,
            )
        except subprocess.TimeoutExpired:
            raise LatexCompileError(f"pdflatex: took longer than {timeout:g} s") from None
        if run.returncode != 0:
            message = _first_error(folder / f"{tex.stem}.log")
            raise LatexCompileError(f"pdflatex: {tex.name}: {message}")
        after = _aux_state(folder, tex.stem)
        if runs > 1 and after == before:
            return runs
        before = after
    raise LatexCompileError(
        f"pdflatex: {tex.name}: the cross-references still changed after {MAX_RUNS} runs"
    )


def compile_pdf(tex: str | Path, pdf: str | Path | None = None, timeout: float = 300.0) -> Path:
    """Compile ``tex`` with pdflatex until its references settle; copy the PDF to ``pdf``.

    ``pdf`` defaults to the ``.tex`` file's name with ``.pdf``, next to it;
    :func:`run_until_stable` runs pdflatex in a temporary folder.

    Raises
    ------
    LatexCompileError
        If pdflatex is not installed, takes longer than ``timeout`` seconds per
        run, reports an error (the message is the log's first ``!`` line), or
        the references do not settle in :data:`MAX_RUNS` runs.
    InputError
        If ``pdf`` is a file that kalman did not compile (it is never replaced).
    """
    tex = Path(tex).resolve()
    if not tex.is_file():
        raise LatexCompileError(f"tex: no such file {tex.name}")
    target = tex.with_suffix(".pdf") if pdf is None else Path(pdf)
    refuse_foreign(target, is_compiled_document, "pdf")  # never over a PDF kalman did not make
    pdflatex_executable()
    with tempfile.TemporaryDirectory(prefix="kalman-latex-") as tmp:
        run_until_stable(tex, Path(tmp), timeout)
        built = Path(tmp) / f"{tex.stem}.pdf"
        if not built.is_file():
            raise LatexCompileError(f"pdflatex: {tex.name}: no PDF was written")
        with temporary_beside(target) as partial:
            shutil.copyfile(built, partial)
    return target
