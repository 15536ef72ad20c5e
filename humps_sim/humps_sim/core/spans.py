"""A series that is zero outside one span, carried as that span alone, losslessly.

A wheel's road input on a smooth road is exactly zero except while the
wheel is on the hump: at 60 km/h over a 3.5 m hump that is about 5 % of an
8 s run.  The pipeline's road message therefore carries, per wheel, the
span of samples where its displacement or velocity is not zero, and the
half-car expands it back into the series the core computes on.  "Zero" is
the bit pattern of +0.0: a -0.0 is kept inside the span, so the expanded
series equals the original bit for bit.
"""

from __future__ import annotations

import numpy as np


def nonzero_span(*series: np.ndarray) -> tuple[int, int]:
    """(start, stop) of the smallest index range holding every sample of ``series`` that is
    not +0.0 (all of equal length); (0, 0) when every sample is +0.0."""
    if not series:
        return 0, 0
    mask = np.zeros(series[0].shape[0], dtype=bool)
    for values in series:
        mask |= np.ascontiguousarray(values, dtype=np.float64).view(np.uint64) != 0
    found = np.flatnonzero(mask)
    if found.size == 0:
        return 0, 0
    return int(found[0]), int(found[-1]) + 1


def expand_spans(samples: int, first_index: int, spans, out: np.ndarray | None = None
                 ) -> np.ndarray:
    """Rows of ``samples`` zeros with ``spans`` (equal-length arrays) from ``first_index``.

    ``out``: an array of shape (len(spans), samples) to fill, or None for a new one.
    """
    rows = len(spans)
    target = np.empty((rows, samples)) if out is None else out
    stop = first_index + (len(spans[0]) if rows else 0)
    target[:, :first_index] = 0.0      # each sample written once: zeros outside the span
    target[:, stop:] = 0.0
    for row, values in enumerate(spans):
        target[row, first_index:stop] = values
    return target
