"""The result bundle every method returns."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass(frozen=True)
class Evaluation:
    """Verdict and quality of a batch of grasps by one method.

    Attributes
    ----------
    force_closure : (...) bool array
        Whether the origin lies in the interior of the method's grasp wrench space.
    quality : (...) float array
        Signed distance from the origin to the boundary (higher is better, <= 0 when not force
        closure): d_min (Eq. 32) for the ellipsoid method, the Ferrari-Canny epsilon for the
        polyhedral one. Wrench units (force units, the torque rows scaled by torque_scale).
    method : str
        The method's name.
    options : mapping
        The options the method ran with (defaults filled in).
    extras : mapping of str to arrays
        The method's further values; also readable as attributes (``evaluation.d1``).
    """

    force_closure: np.ndarray
    quality: np.ndarray
    method: str
    options: Mapping[str, Any] = field(default_factory=dict)
    extras: Mapping[str, Any] = field(default_factory=dict)

    def __getattr__(self, name: str) -> Any:
        if name != "extras" and name in self.__dict__.get("extras", {}):
            return self.__dict__["extras"][name]
        raise AttributeError(f"{type(self).__name__} has no attribute or extra {name!r}.")

    def __getitem__(self, index: Any) -> Evaluation:
        """Index the batch dimensions of every batch-shaped value."""
        batch = self.force_closure.shape
        if not batch:
            raise IndexError("a single grasp's evaluation has no batch dimension to index.")
        extras = {
            key: (value[index] if isinstance(value, np.ndarray) and value.shape[: len(batch)] == batch else value)
            for key, value in self.extras.items()
        }
        return Evaluation(self.force_closure[index], self.quality[index], self.method, self.options, extras)

    def summary(self) -> dict[str, Any]:
        """Plain-Python view of the batch-shaped values (for JSON)."""
        batch = self.force_closure.shape
        out: dict[str, Any] = {
            "method": self.method,
            "force_closure": self.force_closure.tolist(),
            "quality": self.quality.tolist(),
        }
        for key, value in self.extras.items():
            if isinstance(value, np.ndarray) and value.shape == batch:
                out[key] = value.tolist()
        return out


@dataclass(frozen=True)
class Resistance:
    """How large a disturbance of each direction a batch of grasps resists, by one method.

    Attributes
    ----------
    resistance : (..., N) float
        The largest t with -t u in the method's grasp wrench space (wrench units), u the unit
        direction of each disturbance; 0 where the origin is not in it or u leaves a flat one.
    margin : (..., N) float
        resistance / |disturbance|: >= 1 where the grasp holds the disturbance as given.
    directions : (..., N, D) float
        The unit directions u.
    method, options : the method and the options it ran with.
    extras : mapping of str to arrays
        The exact method's ``contact_forces`` (..., N, m, 3) and, with soft contacts,
        ``torsion_moments`` (..., N, m): contact forces that apply -t u (NaN where none was found).
    """

    resistance: np.ndarray
    margin: np.ndarray
    directions: np.ndarray
    method: str
    options: Mapping[str, Any] = field(default_factory=dict)
    extras: Mapping[str, Any] = field(default_factory=dict)

    @property
    def holds(self) -> np.ndarray:
        """(..., N) bool: whether each grasp holds each disturbance as given (margin >= 1)."""
        return self.margin >= 1.0
