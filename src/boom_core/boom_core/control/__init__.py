"""Redundancy-resolved control (paper sec. 2, eq. 3-4): the KKT solve, its terms, one control step."""
