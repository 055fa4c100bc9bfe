"""The inverse of designer.ga.decode, for the tests of the GA's coding only: production code
never encodes gains (a run starts from random chromosomes)."""

import numpy as np


def encode(gains: np.ndarray, *, gain_min: float, gain_max: float,
           bits_per_gain: int) -> np.ndarray:
    """Gains (M, n_genes) -> chromosomes (M, n_genes*bits) of the nearest grid point
    (values outside the bounds are clipped to them). Inverse of `decode` on the grid."""
    gains = np.atleast_2d(np.asarray(gains, dtype=float))
    step = (gain_max - gain_min) / ((1 << bits_per_gain) - 1)
    integers = np.rint((np.clip(gains, gain_min, gain_max) - gain_min) / step).astype(np.int64)
    shifts = np.arange(bits_per_gain - 1, -1, -1, dtype=np.int64)
    bits = (integers[..., None] >> shifts) & 1
    return bits.reshape(gains.shape[0], -1).astype(np.uint8)
