"""The ScenarioSpec ``run`` hook: compare() dispatches custom comparisons after its checks."""

import json
from dataclasses import dataclass

import numpy as np
import pytest
from click.testing import CliRunner

from probrob.cli import main
from probrob.experiments import (ScenarioSpec, compare, option, register_scenario, summary_line,
                                 unregister_scenario)
from probrob.experiments.runner import CUSTOM_DOC_KEYS, summarise_runs, versions
from probrob.experiments.tables import metrics_table, results_table

CALLS: list[dict] = []


def _no_scenario(world, options, profile):
    raise AssertionError("a spec with a run hook must not build scenarios through the runner")


def _no_metrics(result):
    raise AssertionError("a spec with a run hook must not call metrics")


@dataclass(frozen=True)
class TinyOptions:
    offset: float = option(0.0, "added to every score")
    shout: bool = option(False, "upper-case strategy names")


@dataclass(frozen=True)
class TinyProfile:
    draws: int = option(1, "seeded draws averaged per run")


TINY_PROFILES = {"full": TinyProfile(3), "fast": TinyProfile(1), "tiny": TinyProfile(2)}


def tiny_run(spec, *, runs, seed, jobs, world, options, profile, estimators, progress, max_frames):
    """Each strategy's 'score' is its offset plus a seeded draw per run (the mean of
    ``profile.draws`` draws), plus ``options.offset``."""
    CALLS.append({"runs": runs, "seed": seed, "jobs": jobs, "world": world, "options": options,
                  "profile": profile, "estimators": dict(estimators)})
    rng = np.random.default_rng(seed)
    draws = rng.normal(size=(runs, profile.draws)).mean(axis=1) + options.offset
    name = str.upper if options.shout else str
    return {"scenario": spec.name, "world": world or spec.default_world, "seed": seed, "runs": runs,
            "versions": versions(),
            "estimators": {name(n): {"metrics": {"score": summarise_runs(offset + draws)},
                                     "timing": {"episode_ms_median": 1.0}}
                           for n, offset in estimators.items()}}


def keywords_run(spec, **kwargs):
    """Records the keywords the runner passes (one fixed set, whatever the hook accepts)."""
    CALLS.append(sorted(kwargs))
    return {"scenario": spec.name, "world": spec.default_world, "seed": kwargs["seed"],
            "runs": kwargs["runs"], "versions": {},
            "estimators": {"only": {"metrics": {}, "timing": {}}}}


def incomplete_run(spec, **kwargs):
    return {"scenario": spec.name, "estimators": {}}


def _spec(run, name="tiny_hook"):
    return ScenarioSpec(name=name, description="a custom comparison", make_scenario=_no_scenario,
                        estimators={"low": 0.0, "mid": 1.0, "high": 2.0},
                        default_estimators=("low", "high"), metrics=_no_metrics,
                        default_world="synthetic", default_runs=4, run=run,
                        options=TinyOptions, profiles=TINY_PROFILES)


def test_compare_dispatches_to_the_hook_with_the_selected_strategies():
    CALLS.clear()
    doc = compare(_spec(tiny_run), runs=5, seed=3, jobs=2, fast=True)
    assert CALLS == [{"runs": 5, "seed": 3, "jobs": 2, "world": None, "options": TinyOptions(),
                      "profile": TinyProfile(1), "estimators": {"low": 0.0, "high": 2.0}}]
    assert list(doc["estimators"]) == ["low", "high"] and set(CUSTOM_DOC_KEYS) <= set(doc)
    assert (doc["fast"], doc["profile"], doc["options"]) == (True, "fast",
                                                             {"offset": 0.0, "shout": False})
    draws = np.random.default_rng(3).normal(size=5)
    m = doc["estimators"]["high"]["metrics"]["score"]
    np.testing.assert_allclose(m["runs"], 2.0 + draws)
    np.testing.assert_allclose([m["mean"], m["median"], m["std"]],
                               [np.mean(2 + draws), np.median(2 + draws), np.std(2 + draws, ddof=1)])
    doc2 = compare(_spec(tiny_run), ["mid", "low"], seed=3)
    assert list(doc2["estimators"]) == ["mid", "low"] and doc2["runs"] == 4      # spec default


def test_the_hook_gets_the_options_and_the_named_profile_as_objects():
    CALLS.clear()
    doc = compare(_spec(tiny_run), ["mid"], runs=2, seed=3, options={"offset": "0.5", "shout": "yes"},
                  profile="tiny")
    assert CALLS[0]["options"] == TinyOptions(0.5, True) and CALLS[0]["profile"] == TinyProfile(2)
    draws = np.random.default_rng(3).normal(size=(2, 2)).mean(axis=1)
    np.testing.assert_allclose(doc["estimators"]["MID"]["metrics"]["score"]["runs"], 1.5 + draws)
    assert (doc["fast"], doc["profile"], doc["options"]) == (False, "tiny",
                                                             {"offset": 0.5, "shout": True})


def test_hook_named_as_module_function_gets_one_fixed_set_of_keywords():
    CALLS.clear()
    doc = compare(_spec("test_recovery_hook:keywords_run"), runs=2, seed=1)
    assert doc["runs"] == 2 and list(doc["estimators"]) == ["only"] and doc["profile"] == "full"
    assert CALLS == [["estimators", "jobs", "max_frames", "options", "profile", "progress", "runs",
                      "seed", "world"]]


def test_argument_checks_come_before_the_hook():
    CALLS.clear()
    spec = _spec(tiny_run)
    for kwargs, word in (({"runs": 0}, "runs"), ({"seed": -1}, "seed"), ({"jobs": 0}, "jobs"),
                         ({"estimators": ["nope"]}, "estimators"), ({"profile": "huge"}, "profile"),
                         ({"options": {"offst": 1}}, "offst"), ({"options": {"offset": "x"}}, "offset"),
                         ({"profile": "tiny", "fast": True}, "fast"),
                         ({"world": "synthetic:box"}, "world")):
        with pytest.raises(ValueError, match=word):
            compare(spec, **kwargs)
    assert CALLS == []


def test_bad_hooks_and_documents_are_clear_errors():
    with pytest.raises(ValueError, match="run"):
        _spec(42)
    with pytest.raises(ValueError, match="no function"):
        compare(_spec("test_recovery_hook:does_not_exist"), runs=1)
    with pytest.raises(ValueError, match="lacks"):
        compare(_spec(incomplete_run), runs=1)


def test_tables_and_report_tolerate_a_document_without_traces(tmp_path):
    pytest.importorskip("matplotlib")
    from probrob.viz import write_report

    spec = register_scenario(_spec(tiny_run, name="tiny_hook_registered"), replace=True)
    try:
        doc = compare(spec.name, runs=3, seed=0)
        assert "traces" not in doc and "n_steps" not in doc
        assert summary_line(doc) == "tiny_hook_registered: 3 runs, seed 0, world synthetic"
        table = results_table(doc)
        assert table == metrics_table(doc) and "| low |" in table and "score" in table
        written = write_report(doc, tmp_path)
        assert set(written) == {"json", "table"}
        assert json.loads((tmp_path / "results.json").read_text())["runs"] == 3
    finally:
        unregister_scenario("tiny_hook_registered")


def test_cli_compare_runs_a_hook_scenario(tmp_path):
    register_scenario(_spec(tiny_run, name="tiny_hook_cli"), replace=True)
    try:
        runner = CliRunner()
        res = runner.invoke(main, ["compare", "tiny_hook_cli", "-n", "2", "-e", "mid",
                                   "--out", str(tmp_path / "r"), "--no-figures"])
        assert res.exit_code == 0, res.output
        assert "tiny_hook_cli: 2 runs, seed 0" in res.output and "| mid |" in res.output
        bad = runner.invoke(main, ["compare", "tiny_hook_cli", "-e", "nope"])
        assert bad.exit_code == 1 and "unknown estimator 'nope'" in bad.output
        assert "Traceback" not in bad.output
        res = runner.invoke(main, ["compare", "tiny_hook_cli", "-n", "1", "-e", "low", "-o", "shout=true",
                                   "--option", "offset=2", "--profile", "tiny", "--no-figures",
                                   "--json", str(tmp_path / "o.json"), "--out", str(tmp_path / "o")])
        assert res.exit_code == 0, res.output
        doc = json.loads((tmp_path / "o.json").read_text())
        assert doc["options"] == {"offset": 2.0, "shout": True} and doc["profile"] == "tiny"
        assert list(doc["estimators"]) == ["LOW"]
        for args, words in ((["-o", "offset=two"], ("option offset", "expected float", "known options",
                                                    "shout (bool)")),
                            (["-o", "loud=1"], ("no option 'loud'", "offset (float)")),
                            (["-o", "shout"], ("expected KEY=VALUE",)),
                            (["--profile", "huge"], ("no profile 'huge'", "full, fast, tiny")),
                            (["--world", "a,b"], ("one world file", "KEY=VALUE (offset, shout)"))):
            bad = runner.invoke(main, ["compare", "tiny_hook_cli", *args])
            assert bad.exit_code == 1 and "Traceback" not in bad.output, bad.output
            assert len(bad.output.strip().splitlines()) == 1
            assert all(w in bad.output for w in words), bad.output
    finally:
        unregister_scenario("tiny_hook_cli")
