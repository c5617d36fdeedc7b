"""One-off estimators named on the command line: ``-e my_pkg.filters:make_ekf,grid``.

An estimator choice is either the name of one of the scenario's estimators (built in or
from a plug-in) or a reference to a factory ``(scenario) -> Estimator`` of your own:

``module:factory``
    imported like any module (``my_pkg.filters:make_ekf``);
``path/to/file.py:factory``
    a file, executed without changing ``sys.path`` (its folder is on the path only while it
    runs, so it may import a module beside it);
``NAME=module:factory`` or ``NAME=path/to/file.py:factory``
    the same, shown as ``NAME`` in the table; without ``NAME=`` the table names it by the
    factory (``make_ekf``).

The factory is wrapped in an :class:`EstimatorReference`, which carries only the reference
string (a file as its absolute path), so joblib and Dask send it to worker processes by
value and each worker imports the factory itself.

Example
-------
>>> from probrob.experiments import compare                                  # doctest: +SKIP
>>> compare("corridor", ["grid", "mine=filters.py:make_filter"], runs=2)     # doctest: +SKIP
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from probrob.core.plugins import is_file_reference, load_reference

_NAMED = re.compile(r"^([A-Za-z_][\w.-]*)=(.+)$")


@dataclass(frozen=True)
class EstimatorReference:
    """A factory ``(scenario) -> Estimator`` named by ``reference``, imported where it is called.

    Parameters
    ----------
    reference : str
        ``"module:factory"`` or ``"/absolute/path/file.py:factory"``.
    """

    reference: str

    def load(self) -> Callable[[Any], Any]:
        """The factory (imported on first use in each process).

        Raises
        ------
        ValueError
            The reference cannot be imported or does not name a callable.
        """
        factory = load_reference(self.reference, what="estimators")
        if not callable(factory):
            raise ValueError(f"estimators: {self.reference!r} is a {type(factory).__name__}, "
                             "expected a factory (scenario) -> Estimator")
        return factory

    def __call__(self, scenario: Any) -> Any:
        return self.load()(scenario)


def is_reference(choice: str) -> bool:
    """True when an estimator choice is a ``module:factory`` reference rather than a name."""
    return ":" in choice


def parse_reference(choice: str) -> tuple[str, EstimatorReference]:
    """The table name and the loaded-once-checked reference of ``[NAME=]module:factory``.

    A file path is made absolute (workers may start elsewhere). The factory is imported
    here, so that a bad reference fails before any run starts.

    Raises
    ------
    ValueError
        Malformed, not importable, or not a callable (one line, naming the choice).
    """
    match = _NAMED.match(choice)
    name, reference = (match.group(1), match.group(2)) if match else ("", choice)
    module_part, _, attr = reference.rpartition(":")
    if module_part and is_file_reference(module_part):
        reference = f"{Path(module_part).expanduser().resolve()}:{attr}"
    ref = EstimatorReference(reference)
    ref.load()
    return (name or attr.rpartition(".")[2]), ref
