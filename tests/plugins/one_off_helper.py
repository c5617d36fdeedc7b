"""A module beside one_off_filter.py, imported by it."""

CELL_M = 0.2
