"""Analysis: image metrics against the exact reference, studies, charts and reports."""
