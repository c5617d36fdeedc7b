"""Malformed entry points for probrob's plug-in tests (see pyproject.toml)."""

NOT_A_SPEC = 3


def make_grid(scenario):
    raise AssertionError("never called: the name 'grid' belongs to the built-in")
