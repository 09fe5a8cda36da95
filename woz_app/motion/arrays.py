"""The numpy array aliases every package uses (one definition; issue 13's "one maths module").

``FloatArray`` holds float64 values (poses, transforms, positions in metres), ``IntArray`` and
``IndexArray`` integer indices (``np.intp``: what numpy's indexing returns), ``BoolArray``
masks.  Shapes are stated where an alias is used.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

__all__ = ["BoolArray", "FloatArray", "IndexArray", "IntArray"]

FloatArray = npt.NDArray[np.float64]
"""A float64 array."""

IntArray = npt.NDArray[np.intp]
"""An array of indices (``np.intp``)."""

IndexArray = IntArray
"""Another name for :data:`IntArray` (index arrays)."""

BoolArray = npt.NDArray[np.bool_]
"""A boolean mask."""
