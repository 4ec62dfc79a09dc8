"""Export: LaTeX in and out, the derivation record, the document and pdflatex."""
