"""Left-right mirror maps as signed permutations: ``mirror(x)[..., i] = sign[i] * x[..., perm[i]]``.

Plain data (two arrays), so a map pickles from an env in a subprocess to the learner, which
applies it to numpy arrays or (through :attr:`perm` and :attr:`sign`) to torch tensors.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

if TYPE_CHECKING:  # only for the annotation: the maps themselves need no SB3
    from stable_baselines3.common.vec_env import VecNormalize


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


def mirror_normalized(
    mirror: SignedPermutation, observations: ArrayLike, normalizer: VecNormalize | None
) -> NDArray[np.float32]:
    """``mirror`` applied to observations that ``normalizer`` normalized.

    ``normalizer`` None means raw observations. A ``VecNormalize`` with ``norm_obs=False``
    needs no special case: its ``normalize_obs`` and ``unnormalize_obs`` return them as they are.

    The map is defined in raw units and does not commute with per-entry normalization (each
    leg's entries have their own running mean and variance), so the observations are
    unnormalized, mirrored and normalized again with the same statistics. The mirror loss in
    training and the mirror error of the evaluation both go through here, so the two measure
    the same thing.
    """
    raw = normalizer.unnormalize_obs(observations) if normalizer is not None else observations
    mirrored = mirror(raw)
    if normalizer is not None:
        mirrored = normalizer.normalize_obs(mirrored)
    return np.asarray(mirrored, dtype=np.float32)
