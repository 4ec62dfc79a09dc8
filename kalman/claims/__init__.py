"""Claims: the registry of a paper's claims, the comparison of formulas, verdicts and reports."""
