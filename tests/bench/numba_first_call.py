"""The floor of any numba program's first call: import numpy and numba, call one
cached njit function (numba initialises its CPU target on that first call)."""

import numba
import numpy  # noqa: F401  (imported as the product imports it)


@numba.njit(cache=True)
def plus_one(x):
    return x + 1.0


plus_one(1.0)
