"""Riemannian manifolds used by SDS-RM (see :mod:`sdsrm.manifolds.base` for the conventions)."""

from .base import Manifold
from .euclidean import Euclidean
from .product import Product
from .quaternion import (
    UnitQuaternion,
    quat_angle,
    quat_conjugate,
    quat_continuous,
    quat_exp,
    quat_from_axis_angle,
    quat_from_matrix,
    quat_from_rotvec,
    quat_log,
    quat_multiply,
    quat_rotation_vector,
    quat_slerp,
    quat_to_matrix,
)
from .spd import SPD, mandel, mandel_inverse, sym_function
from .sphere import Sphere

__all__ = [
    "Manifold",
    "Euclidean",
    "Sphere",
    "UnitQuaternion",
    "SPD",
    "Product",
    "mandel",
    "mandel_inverse",
    "sym_function",
    "quat_multiply",
    "quat_conjugate",
    "quat_continuous",
    "quat_exp",
    "quat_log",
    "quat_from_matrix",
    "quat_to_matrix",
    "quat_from_rotvec",
    "quat_from_axis_angle",
    "quat_angle",
    "quat_rotation_vector",
    "quat_slerp",
]
