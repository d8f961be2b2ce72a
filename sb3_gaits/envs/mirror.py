"""Left-right mirror maps as signed permutations: ``mirror(x)[..., i] = sign[i] * x[..., perm[i]]``.

Plain data (two arrays), so a map pickles from an env in a subprocess to the learner, which
applies it to numpy arrays or (through :attr:`perm` and :attr:`sign`) to torch tensors.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray


class SignedPermutation:
    """A linear map that permutes the last axis and flips signs.

    :param perm: source index of each output entry.
    :param sign: +1 or -1 per output entry.
    """

    def __init__(self, perm: ArrayLike, sign: ArrayLike):
        self.perm = np.asarray(perm, dtype=np.intp)
        self.sign = np.asarray(sign, dtype=np.float64)
        if self.perm.shape != self.sign.shape or self.perm.ndim != 1:
            raise ValueError("perm and sign must be 1-d arrays of the same length")
        if sorted(self.perm.tolist()) != list(range(len(self.perm))):
            raise ValueError("perm must be a permutation of 0..n-1")

    @classmethod
    def concatenate(cls, parts: Sequence[SignedPermutation]) -> SignedPermutation:
        """Block-diagonal composition: each part acts on its own consecutive block."""
        perms, signs, offset = [], [], 0
        for part in parts:
            perms.append(part.perm + offset)
            signs.append(part.sign)
            offset += len(part)
        return cls(np.concatenate(perms), np.concatenate(signs))

    def __len__(self) -> int:
        return len(self.perm)

    def __call__(self, x: ArrayLike) -> NDArray:
        x = np.asarray(x)
        if x.shape[-1] != len(self):
            raise ValueError(f"mirror map is for vectors of size {len(self)}, got {x.shape[-1]}")
        return (x[..., self.perm] * self.sign).astype(x.dtype, copy=False)

    def __repr__(self) -> str:
        return f"SignedPermutation(n={len(self)})"


def swap_halves(n: int) -> SignedPermutation:
    """Swap the first and second half of a vector of even size ``n`` (left <-> right)."""
    half = n // 2
    return SignedPermutation(np.r_[half:n, 0:half], np.ones(n))
