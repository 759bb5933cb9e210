"""Comparing runs in the paper's form: "descending max error 5.8° → 1.9°, 67 % better".

Improvement is measured on magnitudes, so a signed figure (the most negative error) improves
when it comes closer to zero: improvement = (|before| − |after|) / |before| · 100 %.
"""

from __future__ import annotations

import math


def improvement(before: float, after: float) -> float:
    """Percentage improvement of ``after`` over ``before`` (lower magnitude is better).

    Args:
        before: Baseline figure (any unit).
        after: Compared figure (same unit).

    Returns:
        (|before| − |after|)/|before|·100 [%]; NaN if ``before`` is zero or either is not finite.
    """
    if not (math.isfinite(before) and math.isfinite(after)) or before == 0.0:
        return math.nan
    return (abs(before) - abs(after)) / abs(before) * 100.0


def phrase(label: str, before: float, after: float, *, unit: str = '°',
           digits: int = 2) -> str:
    """The paper's sentence for one figure.

    Example: ``phrase('descending max error', 5.8, 1.9, digits=1)`` →
    ``'descending max error 5.8° → 1.9°, 67 % better'``.

    Args:
        label: What the figure is.
        before: Baseline value.
        after: Compared value.
        unit: Unit suffix.
        digits: Decimals.
    """
    pct = improvement(before, after)
    head = f'{label} {before:.{digits}f}{unit} → {after:.{digits}f}{unit}'
    if math.isnan(pct):
        return f'{head}, n/a'
    if round(pct) == 0:
        return f'{head}, unchanged'
    return f'{head}, {abs(pct):.0f} % {"better" if pct > 0 else "worse"}'
