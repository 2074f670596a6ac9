"""Rigid poses as 4x4 homogeneous matrices, as the importers read and compose them."""
from __future__ import annotations

import numpy as np


def pose(R: np.ndarray, p: np.ndarray) -> np.ndarray:
    """The 4x4 pose of rotation ``R`` and translation ``p``."""
    X = np.eye(4)
    X[:3, :3] = R
    X[:3, 3] = p
    return X


def inverse(X: np.ndarray) -> np.ndarray:
    """The inverse of a rigid pose (exact: the rotation's transpose)."""
    R = X[:3, :3]
    return pose(R.T, -R.T @ X[:3, 3])


def apply(X: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Points (n x 3) carried by the pose ``X``."""
    return points @ X[:3, :3].T + X[:3, 3]
