"""A stub."""


def f(x):
    raise NotImplementedError
