"""The fulcrum table: one frozen record of named arrays, one row per fulcrum."""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

__all__ = ["FulcrumTable"]


@dataclass(frozen=True)
class FulcrumTable:
    """Fulcrums as named arrays (n rows), in the planner's units.

    ``kind`` MFP/AFP/AIFP; ``segment``; ``t_s`` [s]; ``position_m`` (n, 3) the tool point;
    ``ideal_m`` (n, 3) the point of the ideal path the fulcrum stands for; ``euler_rad`` (n, 3)
    Φ, Θ, Ψ of the tool frame; ``link_rad`` (n, 5) Θ'1..Θ'5; ``corrected`` moved into the
    working space; ``turned_rad`` the orientation change of a correction [rad];
    ``orientation_error_rad`` an AIFP's angle from the orientation interpolated between its
    fulcrums [rad]; ``s`` the path
    parameter of the ideal point (MFP, AFP; NaN for an AIFP); ``key`` the path-order key.
    """

    kind: np.ndarray
    segment: np.ndarray
    t_s: np.ndarray
    position_m: np.ndarray
    ideal_m: np.ndarray
    euler_rad: np.ndarray
    link_rad: np.ndarray
    corrected: np.ndarray
    turned_rad: np.ndarray
    orientation_error_rad: np.ndarray
    s: np.ndarray
    key: np.ndarray

    def __len__(self) -> int:
        return len(self.kind)

    @classmethod
    def concat(cls, tables) -> FulcrumTable:
        """The rows of ``tables`` one after the other."""
        tables = list(tables)
        return cls(**{f.name: np.concatenate([getattr(t, f.name) for t in tables]) for f in fields(cls)})

    def take(self, rows) -> FulcrumTable:
        """The rows ``rows`` (indices or a mask), in that order."""
        return FulcrumTable(**{f.name: getattr(self, f.name)[rows] for f in fields(self)})
