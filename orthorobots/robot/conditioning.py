"""Conditioning of 3x3 positional Jacobians: pure array functions, any framework's Jacobians.

The conditioning index of the paper is ``k^-1 = sigma_min / sigma_max`` (its eq. 1).
"""

from __future__ import annotations

import numpy as np

from orthorobots.exceptions import InvalidParameter
from orthorobots.robot.trigpoly import cos_third_arccos

__all__ = ["gram_inverse_condition", "gram_singular_values", "inverse_condition", "singular_values"]


def singular_values(jacobians: np.ndarray) -> np.ndarray:
    """Singular values of a stack of 3x3 matrices, largest first.

    Closed form (eigenvalues of ``J^T J`` by the trigonometric solution of the characteristic cubic, its
    ``cos(arccos(y) / 3)`` by :func:`orthorobots.robot.trigpoly.cos_third_arccos`), vectorised;
    the smallest is recovered from ``det(J)^2 / (lambda_1 lambda_2)`` so that it keeps full relative precision near
    singularities.

    Parameters
    ----------
    jacobians : array_like, shape (..., 3, 3)

    Returns
    -------
    numpy.ndarray, shape (..., 3)
        ``sigma_1 >= sigma_2 >= sigma_3 >= 0``.

    Examples
    --------
    >>> singular_values(np.diag([3.0, 1.0, 2.0]))
    array([3., 2., 1.])
    """
    jac = _matrices(jacobians)
    c0, c1, c2 = jac[..., :, 0], jac[..., :, 1], jac[..., :, 2]

    def dot(u, v):
        return u[..., 0] * v[..., 0] + u[..., 1] * v[..., 1] + u[..., 2] * v[..., 2]

    det_j = np.linalg.det(jac) if jac.ndim == 2 else _det3(jac)
    return gram_singular_values(dot(c0, c0), dot(c1, c1), dot(c2, c2), dot(c0, c1), dot(c0, c2), dot(c1, c2), det_j)


def _matrices(jacobians) -> np.ndarray:
    """``jacobians`` as a float array of shape ``(..., 3, 3)``, else :class:`InvalidParameter`."""
    try:
        jac = np.asarray(jacobians, dtype=float)
    except (TypeError, ValueError):
        raise InvalidParameter("jacobians", type(jacobians).__name__, "an array of numbers of shape (..., 3, 3)") \
            from None
    if jac.ndim < 2 or jac.shape[-2:] != (3, 3):
        raise InvalidParameter("jacobians", f"an array of shape {jac.shape}", "shape (..., 3, 3): 3x3 matrices")
    return jac


def gram_singular_values(a11, a22, a33, a12, a13, a23, det_j) -> np.ndarray:
    """Singular values ``sigma_1 >= sigma_2 >= sigma_3`` of 3x3 matrices given by the entries of their Gram matrix
    ``J^T J`` and their determinant (see :func:`singular_values`): shape ``(..., 3)``."""
    q = (a11 + a22 + a33) / 3.0
    p1 = a12 * a12 + a13 * a13 + a23 * a23
    p2 = (a11 - q) ** 2 + (a22 - q) ** 2 + (a33 - q) ** 2 + 2.0 * p1
    p = np.sqrt(p2 / 6.0)
    safe_p = np.where(p > 0, p, 1.0)
    b11, b22, b33 = (a11 - q) / safe_p, (a22 - q) / safe_p, (a33 - q) / safe_p
    b12, b13, b23 = a12 / safe_p, a13 / safe_p, a23 / safe_p
    det_b = b11 * (b22 * b33 - b23 * b23) - b12 * (b12 * b33 - b23 * b13) + b13 * (b12 * b23 - b22 * b13)
    cos_phi = cos_third_arccos(det_b / 2.0)  # cos(phi), phi = arccos(det_b / 2) / 3 in [0, pi / 3]
    sin_phi = np.sqrt(np.maximum(1.0 - cos_phi * cos_phi, 0.0))
    lam1 = np.where(p > 0, q + 2.0 * p * cos_phi, q)
    # cos(phi + 2 pi / 3) = -cos(phi) / 2 - sin(phi) sqrt(3) / 2
    lam3_direct = np.where(p > 0, q - p * (cos_phi + np.sqrt(3.0) * sin_phi), q)
    lam2 = np.maximum(3.0 * q - lam1 - lam3_direct, 0.0)
    denom = lam1 * lam2
    lam3 = np.where(denom > 0, det_j * det_j / np.where(denom > 0, denom, 1.0), np.maximum(lam3_direct, 0.0))
    lam3 = np.minimum(lam3, lam2)
    return np.sqrt(np.stack([np.maximum(lam1, 0.0), lam2, lam3], axis=-1))


def gram_inverse_condition(a11, a22, a33, a12, a13, a23, det_j) -> np.ndarray:
    """``k^-1 = sigma_min / sigma_max`` from the Gram entries and the determinant (see :func:`inverse_condition`)."""
    sigma = gram_singular_values(a11, a22, a33, a12, a13, a23, det_j)
    top = sigma[..., 0]
    return np.where(top > 0, sigma[..., 2] / np.where(top > 0, top, 1.0), 0.0)


def _det3(jac: np.ndarray) -> np.ndarray:
    """Determinants of a stack of 3x3 matrices (explicit, faster than LAPACK for many tiny matrices)."""
    return (jac[..., 0, 0] * (jac[..., 1, 1] * jac[..., 2, 2] - jac[..., 1, 2] * jac[..., 2, 1])
            - jac[..., 0, 1] * (jac[..., 1, 0] * jac[..., 2, 2] - jac[..., 1, 2] * jac[..., 2, 0])
            + jac[..., 0, 2] * (jac[..., 1, 0] * jac[..., 2, 1] - jac[..., 1, 1] * jac[..., 2, 0]))


def inverse_condition(jacobians: np.ndarray) -> np.ndarray:
    """The conditioning index ``k^-1 = sigma_min / sigma_max`` of each 3x3 matrix (0 for a zero matrix).

    Parameters
    ----------
    jacobians : array_like, shape (..., 3, 3)

    Returns
    -------
    numpy.ndarray, shape (...)
        Values in ``[0, 1]``; 1 for an isotropic matrix, 0 at a singularity.

    Examples
    --------
    >>> round(float(inverse_condition(np.diag([2.0, 1.0, 4.0]))), 12)
    0.25
    """
    sigma = singular_values(jacobians)
    top = sigma[..., 0]
    return np.where(top > 0, sigma[..., 2] / np.where(top > 0, top, 1.0), 0.0)
