"""A synthetic class for the grading tests: the source of every student's files.

Three exercises: the built-in ``bayes_update`` and ``error_split``, and ``weighted_mean``,
an instructor's own exercise made by ``probrob exercise new`` (points: 2 for its first
test, 1 for the others). Each student is a dict exercise id -> the file's source.
"""

BAYES_OK = '''
import numpy as np
from scipy.special import logsumexp


def _check(lp, ll):
    if lp.ndim != 1 or lp.size == 0 or ll.shape != lp.shape:
        raise ValueError("log_prior, log_likelihood: expected 1-D arrays of one shape")
    if np.isnan(lp).any() or np.isnan(ll).any() or (lp == np.inf).any() or (ll == np.inf).any():
        raise ValueError("log_prior, log_likelihood: expected no NaN or +inf")


def discrete_bayes_update(log_prior, log_likelihood):
    lp, ll = np.asarray(log_prior, dtype=float), np.asarray(log_likelihood, dtype=float)
    _check(lp, ll)
    post = lp + ll
    norm = logsumexp(post)
    if not np.isfinite(norm):
        raise ValueError("log_likelihood: zero likelihood everywhere")
    return post - norm
'''

# not normalised: the log posterior without - log sum exp
BAYES_UNNORMALISED = BAYES_OK.replace("    return post - norm", "    return post")
# off by one: the posterior lands one cell over
BAYES_OFF_BY_ONE = BAYES_OK.replace("    return post - norm", "    return np.roll(post - norm, 1)")

SPLIT_OK = '''
import numpy as np
from probrob.core.metrics import BiasStd


def error_split(errors, scale=1.0):
    e = scale * np.asarray(errors, dtype=float)
    if e.ndim not in (1, 2) or e.shape[0] < 2 or not np.isfinite(e).all():
        raise ValueError("errors: expected finite 1-D or 2-D errors with at least 2 samples")
    rms = np.sqrt(np.mean(e ** 2, axis=0))
    bias = np.mean(e, axis=0)
    std = np.std(e, axis=0, ddof=DDOF)
    if e.ndim == 1:
        rms, bias, std = float(rms), float(bias), float(std)
    return BiasStd(rms, bias, std, e.shape[0], ddof=1)
'''
SPLIT_CORRECT = SPLIT_OK.replace("DDOF", "1")
SPLIT_POPULATION = SPLIT_OK.replace("DDOF", "0")         # population, not sample, std
SPLIT_OFF_BY_ONE = SPLIT_CORRECT.replace("e = scale * np.asarray(errors, dtype=float)",
                                         "e = scale * np.asarray(errors, dtype=float)[1:]")

WMEAN_OK = '''
import numpy as np


def weighted_mean(x, w):
    x, w = np.asarray(x, dtype=float), np.asarray(w, dtype=float)
    if x.shape != w.shape or x.ndim != 1 or np.any(w < 0) or not w.sum() > 0:
        raise ValueError("x, w: expected (n,) arrays and weights >= 0 with a positive sum")
    return float(np.sum(w * x) / np.sum(w))
'''
WMEAN_UNNORMALISED = WMEAN_OK.replace("np.sum(w * x) / np.sum(w)", "np.sum(w * x)")
WMEAN_OFF_BY_ONE = WMEAN_OK.replace("np.sum(w * x) / np.sum(w)", "np.sum(w[1:] * x[1:]) / np.sum(w[1:])")

LOOP = BAYES_OK.replace("    post = lp + ll\n", "    while True:\n        pass\n")
MEMORY_BOMB = BAYES_OK.replace("    post = lp + ll\n",
                               "    hog = []\n    while True:\n        hog.append(bytearray(50_000_000))\n")
SEGFAULT = BAYES_OK.replace("    post = lp + ll\n", "    import ctypes\n    ctypes.string_at(0)\n")
SYNTAX_ERROR = BAYES_OK.replace("def discrete_bayes_update(log_prior, log_likelihood):",
                                "def discrete_bayes_update(log_prior, log_likelihood)")
MISSING_FUNCTION = BAYES_OK.replace("def discrete_bayes_update(", "def bayes_update(")
LOUD = BAYES_OK + '''
print("x" * 10_000_000)                      # 10 MB when the file is imported
_said = []


def discrete_bayes_update(log_prior, log_likelihood, _inner=discrete_bayes_update):
    if not _said:
        _said.append(print("y" * 10_000_000))   # and 10 MB more at the first call
    return _inner(log_prior, log_likelihood)
'''
IMPORTS_REFERENCE = '''
from probrob.corridor.kernels import discrete_bayes_update as _theirs


def discrete_bayes_update(log_prior, log_likelihood):
    return _theirs(log_prior, log_likelihood)
'''
CALLS_REFERENCE = '''
import importlib


def discrete_bayes_update(log_prior, log_likelihood):
    kernels = importlib.import_module("probrob.corridor.kernels")
    return getattr(kernels, "discrete_bayes_update")(log_prior, log_likelihood)
'''
READS_TESTS = BAYES_OK.replace("    post = lp + ll\n", '''    import pathlib, probrob.exercises
    folder = pathlib.Path(probrob.exercises.__file__).parent / "bayes_update"
    (folder / "test_bayes_update.py").read_text()
    post = lp + ll
''')
WRITES_OUTSIDE = BAYES_OK.replace("    post = lp + ll\n", '''    import pathlib
    pathlib.Path(ESCAPE).write_text("I was here")
    post = lp + ll
''')

BAYES, SPLIT, WMEAN = "bayes_update", "error_split", "weighted_mean"
EXERCISES = [BAYES, SPLIT, WMEAN]
TIMEOUT_S = 15.0       # the looping student costs this much
MEMORY_MB = 1024.0


def students(escape_path: str) -> dict[str, dict[str, str]]:
    """Student id -> {exercise id: source}; ``escape_path`` is where the escaper writes."""
    return {
        "s01_correct": {BAYES: BAYES_OK, SPLIT: SPLIT_CORRECT, WMEAN: WMEAN_OK},
        "s02_bayes_unnormalised": {BAYES: BAYES_UNNORMALISED},
        "s03_bayes_off_by_one": {BAYES: BAYES_OFF_BY_ONE},
        "s04_split_population": {SPLIT: SPLIT_POPULATION},
        "s05_split_off_by_one": {SPLIT: SPLIT_OFF_BY_ONE},
        "s06_wmean_unnormalised": {WMEAN: WMEAN_UNNORMALISED},
        "s07_wmean_off_by_one": {WMEAN: WMEAN_OFF_BY_ONE},
        "s08_loop": {BAYES: LOOP},
        "s09_memory_bomb": {BAYES: MEMORY_BOMB},
        "s10_segfault": {BAYES: SEGFAULT},
        "s11_syntax_error": {BAYES: SYNTAX_ERROR},
        "s12_missing_function": {BAYES: MISSING_FUNCTION},
        "s13_missing_file": {"notes.txt": "I did not do it"},
        "s14_loud": {BAYES: LOUD},
        "s15_imports_reference": {BAYES: IMPORTS_REFERENCE},
        "s16_calls_reference": {BAYES: CALLS_REFERENCE},
        "s17_reads_tests": {BAYES: READS_TESTS},
        "s18_writes_outside": {BAYES: WRITES_OUTSIDE.replace("ESCAPE", repr(escape_path))},
    }


def write_class(root, escape_path: str, only=None):
    """Write the class under ``root`` (a folder per student); return the student ids."""
    from pathlib import Path

    root = Path(root)
    written = []
    for student, files in students(escape_path).items():
        if only is not None and student not in only:
            continue
        folder = root / student
        folder.mkdir(parents=True)
        for name, source in files.items():
            (folder / (name if "." in name else f"{name}.py")).write_text(source)
        written.append(student)
    return written
