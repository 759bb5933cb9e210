"""Matplotlib figures (Agg backend, PNG files) for reports; degrees and MPa on the axes."""
