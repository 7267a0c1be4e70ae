"""Reference plants from docs/architecture.md ("Public reference examples") and seeded test
systems."""

from __future__ import annotations

import control
import numpy as np

__all__ = ["jordan_plant", "random_stable", "two_input_example"]


def two_input_example() -> control.StateSpace:
    """Two-input, two-output plant with characteristic polynomial s⁴ + 6s³ + 50s² + 88s + 80."""
    a = np.array([[-1.0, -1, 0, 0], [1, -1, 0, 0], [0, 0, -2, 6], [0, 0, -6, -2]])
    b = np.array([[1.0, 0], [0, 0], [0, 1], [0, 0]])
    h = np.array([[1.0, 0, 0, 0], [0, 0, 1, 0]])
    return control.ss(a, b, h, np.zeros((2, 2)))


def jordan_plant() -> control.StateSpace:
    """Diagonal (Jordan-form) plant A = diag(-1, -2, -10) of the model-reduction example."""
    a = np.diag([-1.0, -2.0, -10.0])
    b = np.array([[1.0, 0], [0, 1], [2, 0]])
    c = np.array([[1.0, 0, 0], [0, 1, 1]])
    return control.ss(a, b, c, np.zeros((2, 2)))


def random_stable(seed: int, n: int, p: int, m: int, d: bool = True) -> control.StateSpace:
    """Seeded random stable system (Gaussian A shifted so its rightmost eigenvalue is -0.5)."""
    rng = np.random.default_rng(seed)
    a = rng.standard_normal((n, n))
    a -= (np.linalg.eigvals(a).real.max() + 0.5) * np.eye(n)
    b = rng.standard_normal((n, m))
    c = rng.standard_normal((p, n))
    dd = rng.standard_normal((p, m)) if d else np.zeros((p, m))
    return control.ss(a, b, c, dd)
