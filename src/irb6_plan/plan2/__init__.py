"""PLAN2 (the paper's Section 2): main fulcrums -> AFPs (formula 1) -> AIFPs (formulas 2, 3)."""

from .afp import afp_divisions, euler_travel
from .aifp import ORIENTATION_RATIO, initial_divisions_accurate, initial_divisions_rough, r2_m
from .generate import plan

__all__ = [
    "ORIENTATION_RATIO",
    "afp_divisions",
    "euler_travel",
    "initial_divisions_accurate",
    "initial_divisions_rough",
    "plan",
    "r2_m",
]
