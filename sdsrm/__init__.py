"""sdsrm: stable dynamical systems on Riemannian manifolds (SDS-RM).

A reference implementation of Saveriano, Abu-Dakka & Kyrki, "Learning stable robotic skills
on Riemannian manifolds", Robotics and Autonomous Systems 169 (2023).

>>> from sdsrm import SDSRM
>>> from sdsrm.manifolds import UnitQuaternion
>>> model = SDSRM(UnitQuaternion(), n_components=10).fit(demos, dt=0.03)   # doctest: +SKIP
>>> path = model.rollout(demos[0][0], n_steps=200)                          # doctest: +SKIP
"""

from .fileio import ModelFileError
from .model import SDSRM, NotFittedError, Reproduction
from .preprocess import DemoError

__all__ = ["SDSRM", "Reproduction", "NotFittedError", "DemoError", "ModelFileError"]
__version__ = "0.1.0"
