"""The result every estimator returns."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Estimates:
    """The estimates of one method over one capture.

    Attributes
    ----------
    method : str
        SPEC section 2 name.
    time : numpy.ndarray of int64
        Sample at which each estimate became known (always < n).
    speed : numpy.ndarray of float64
        The estimates, rev/s.
    counts : dict of str -> numpy.ndarray
        The integer counts behind each estimate where the method has them (``nep``, ``ndt``).
    """

    method: str
    time: np.ndarray
    speed: np.ndarray
    counts: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return int(self.speed.size)
