"""Choosing among admissible solutions at singular states (docs/plan2.md, "Choice"). Fulcrums
outside the working space are corrected by :func:`irb6_plan.kinematics.nearest_admissible`."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..errors import SingularStateError
from ..summary import SingularChoice

__all__ = ["Choice", "SingularQuestion", "choose_solution", "nearest_solution"]


@dataclass(frozen=True)
class SingularQuestion:
    """What PLAN2 announces at a singular state: where, which state, the admissible link
    coordinates [rad] (a row of NaN where an option has none, such as "stop"), the previous
    fulcrum's link coordinates [rad] for reference, and, where the options are more than link
    coordinates (the Θ'5 window: jump, stay, stop), a label for each; ``default``: the index the
    task's own policy takes where nobody answers (None: no policy decides this question)."""

    where: str
    states: list[str]
    alternatives: np.ndarray
    previous: np.ndarray
    labels: tuple[str, ...] = ()
    default: int | None = None


Chooser = Callable[[SingularQuestion], int]
"""Asked at a singular state (the dialog asks the user); returns an index into alternatives.
A chooser may carry a ``by`` attribute naming who answers (default "user"), and may return
None to leave the question to the task's policy."""


@dataclass(frozen=True)
class Choice:
    """A recorded choice at a singular state."""

    where: str
    states: list[str]
    alternatives_deg: list[list[float]]
    chosen: int
    by: str
    mfp: int | None = None
    """The MFP (0-based, as the task file's ``fulcrum[i]``) where the choice was made, if at one."""

    def record(self, mfp_index: dict[int, int] | None = None) -> SingularChoice:
        """As the summary records it; ``mfp_index`` (MFP -> its 1-based CSV fulcrum number) puts
        the CSV's number in ``where`` (the only numbering the summary and the messages use)."""
        where = self.where
        if self.mfp is not None and mfp_index:
            where = where.replace(f"fulcrum[{self.mfp}]", f"fulcrum {mfp_index[self.mfp]} (MFP {self.mfp + 1})")
        return SingularChoice(where, tuple(self.states), tuple(tuple(a) for a in self.alternatives_deg),
                              self.chosen, self.by)


def nearest_solution(alternatives: np.ndarray, previous: np.ndarray) -> np.ndarray:
    """The alternative (k, 5) [rad] with the smallest largest joint difference to ``previous``."""
    return alternatives[int(np.argmin(np.max(np.abs(alternatives - previous), axis=-1)))]


def choose_solution(alternatives: np.ndarray, previous: np.ndarray, policy: str, where: str,
                    states: list[str], chooser: Chooser | None = None) -> tuple[np.ndarray, Choice]:
    """Pick one of several admissible link coordinates (k, 5) [rad].

    ``chooser`` (interactive) decides if given; else the policy: ``nearest`` (smallest largest
    joint difference to ``previous``), ``first`` (the closed form's order), ``error``
    (raise :class:`SingularStateError` listing the alternatives).
    """
    alts_deg = np.round(np.rad2deg(alternatives), 9).tolist()
    k = chooser(SingularQuestion(where, states, alternatives, previous)) if chooser is not None else None
    if k is not None:
        k = int(k)
        by = getattr(chooser, "by", "user")
    elif policy == "nearest":
        k = int(np.flatnonzero((alternatives == nearest_solution(alternatives, previous)).all(-1))[0])
        by = "policy nearest"
    elif policy == "first":
        k, by = 0, "policy first"
    else:
        raise SingularStateError(
            f"{where}: singular state ({', '.join(states) or 'several solutions'}) with "
            f"{len(alternatives)} admissible link coordinates {alts_deg} deg, and "
            "generation.singular = 'error'; choose 'nearest' or 'first' to plan through it",
            where=where, alternatives=alternatives,
        )
    if not 0 <= k < len(alternatives):
        raise SingularStateError(f"{where}: choice {k} is not one of 0..{len(alternatives) - 1}", where=where)
    return alternatives[k], Choice(where, states, alts_deg, k, by)



