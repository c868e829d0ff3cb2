"""The paper's numerical examples (Makita & Makihara, section 4): the cases as grasps, the
values the paper prints beside the verified ones (one file, ``values.json``), and per-direction
bar charts like its Fig. 4 and 6."""

from cagegrasp.planner.paper.cases import (
    PAPER_FRICTION,
    PAPER_GRAVITY,
    PAPER_TAU_MAX,
    SQUARE_CASES,
    SQUARE_CONTACTS,
    T_DEPTH,
    PaperCase,
    paper_cases,
    paper_values,
    square_case,
    t_case_2d,
    t_case_3d,
)

__all__ = [
    "PAPER_FRICTION",
    "PAPER_GRAVITY",
    "PAPER_TAU_MAX",
    "SQUARE_CASES",
    "SQUARE_CONTACTS",
    "T_DEPTH",
    "PaperCase",
    "paper_cases",
    "paper_values",
    "square_case",
    "t_case_2d",
    "t_case_3d",
]
