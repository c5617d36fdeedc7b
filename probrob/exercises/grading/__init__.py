"""Grading a class: ``probrob exercise grade``, ``new`` and ``gradescope-bundle``."""
