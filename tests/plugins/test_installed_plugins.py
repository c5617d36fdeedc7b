"""An installed plug-in package adds an estimator, a scenario with its world and an exercise;
broken entry points are one error line each and the built-ins keep working.

Every test runs ``python -m probrob`` in a subprocess against the packages that the
``plugin_site`` fixture pip-installed (see conftest.py).
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
import textwrap

from pathlib import Path

import pytest


HERE = Path(__file__).resolve().parent

DEMO = "probrob-plugin-demo 0.1.0"
MALFORMED = "probrob-plugin-malformed 0.0.1"


def error_lines(proc: subprocess.CompletedProcess) -> list[str]:
    """The ``probrob: error:`` lines of a run's stderr (each must be one line)."""
    return [line for line in proc.stderr.splitlines() if line.startswith("probrob: error: ")]


def _listing(stdout: str) -> dict[str, list[str]]:
    """scenario name -> its indented lines, from ``probrob list``."""
    out: dict[str, list[str]] = {}
    name = None
    for line in stdout.splitlines():
        if line and not line[0].isspace():
            name = line.split(":")[0]
            out[name] = []
        elif name is not None:
            out[name].append(line.strip())
    return out


@pytest.mark.sim
def test_list_says_where_each_entry_comes_from_and_reports_broken_plugins(run_probrob):
    proc = run_probrob("list")
    assert proc.returncode == 0, proc.stderr
    listing = _listing(proc.stdout)
    assert "estimators: grid*, particle*, kalman* (built in); metropolis_pf (probrob-plugin-demo 0.1.0)" \
        in listing["corridor"][0]
    assert listing["corridor"][1].endswith("from: built in")
    assert listing["short_corridor"][0].startswith(f"estimators: grid*, metropolis_pf ({DEMO})")
    assert listing["short_corridor"][1].endswith(f"from: {DEMO}")
    assert f"plug-in worlds: short_corridor ({DEMO})" in proc.stdout
    assert "tracking" in listing and "broken_filter" not in proc.stdout and "not_a_spec" not in listing
    errors = error_lines(proc)
    assert len(errors) == len(proc.stderr.strip().splitlines()) - proc.stderr.count("pybullet build time")
    expected = [  # (plug-in, group, entry, what is wrong)
        (DEMO, "probrob.estimators.corridor", "broken_filter", "ImportError"),
        (MALFORMED, "probrob.scenarios", "not_a_spec", "expected a ScenarioSpec"),
        (MALFORMED, "probrob.estimators.corridor", "grid", "already taken (built in)"),
        (MALFORMED, "probrob.estimators.no_such_scenario", "orphan", "no scenario named"),
        (MALFORMED, "probrob.worlds", "clashing", "the world 'corridor'"),
    ]
    for plugin, group, name, problem in expected:
        assert [e for e in errors if f"plug-in {plugin}:" in e and f"'{name}' in group '{group}'" in e
                and problem in e], f"no error line for {group} {name}: {errors}"
    assert len(errors) == len(expected)


@pytest.mark.sim
def test_plugin_estimator_runs_beside_a_builtin_in_one_table(run_probrob, tmp_path):
    proc = run_probrob("compare", "corridor", "-e", "metropolis_pf,grid", "--fast", "--runs", "2",
                       "--no-figures", "--json", "doc.json")
    assert proc.returncode == 0, proc.stderr
    assert "| metropolis_pf |" in proc.stdout and "| grid |" in proc.stdout
    doc = json.loads((tmp_path / "doc.json").read_text())
    assert list(doc["estimators"]) == ["metropolis_pf", "grid"] and doc["runs"] == 2
    # the built-in grid, not the malformed plug-in's clashing "grid" (which would raise)
    assert doc["estimators"]["grid"]["metrics"]["localized"]["mean"] == 1.0


@pytest.mark.sim
def test_plugin_scenario_runs_on_its_own_world_file(run_probrob, tmp_path, plugin_site):
    proc = run_probrob("compare", "short_corridor", "--fast", "--runs", "1", "-e", "grid,metropolis_pf",
                       "--no-figures", "--json", "doc.json")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads((tmp_path / "doc.json").read_text())
    world = plugin_site / "probrob_plugin_demo" / "worlds" / "short_corridor.toml"
    assert doc["world"] == str(world) and doc["n_steps"] == 12
    assert set(doc["estimators"]) == {"grid", "metropolis_pf"}
    # the plug-in's world by name, under a built-in scenario
    proc = run_probrob("compare", "corridor", "--world", "short_corridor", "-e", "kalman", "--fast",
                       "--runs", "1", "--no-figures", "--json", "doc2.json")
    assert proc.returncode == 0, proc.stderr
    assert json.loads((tmp_path / "doc2.json").read_text())["world"] == str(world)


def test_check_estimator_runs_on_the_plugin_estimator(plugin_env):
    code = textwrap.dedent("""
        import numpy as np
        from types import SimpleNamespace
        from probrob.corridor import CorridorMap, DetectorModel, OdometryNoise
        from probrob.corridor.synthetic import simulate_episode
        from probrob.testing import CheckEpisode, check_estimator
        from probrob_plugin_demo.filters import make_metropolis_pf

        models = SimpleNamespace(corridor_map=CorridorMap(12.0, (2.0, 6.5, 9.2), 0.9),
                                 odometry_noise=OdometryNoise(0.03, 0.1),
                                 detector_model=DetectorModel(0.9, 0.05, 0.04, 1.2))
        e = simulate_episode(models.corridor_map, models.odometry_noise, models.detector_model,
                             n_steps=10, rng=3)
        episode = CheckEpisode(controls=list(e.controls), observations=list(e.observations[1:]),
                               bad_controls=[np.array([np.nan]), "forward"], bad_observations=["door"])
        est = make_metropolis_pf(models)
        check_estimator(est, episode)
        names = [c.func.__name__ for _, c in check_estimator(est, episode, generate_only=True)]
        print(len(names), type(est).__name__, est.resampler.__module__)
    """)
    proc = subprocess.run([sys.executable, "-c", code], env=plugin_env, capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    n_checks, cls, module = proc.stdout.split()[-3:]
    assert int(n_checks) >= 10 and cls == "ParticleFilter" and module == "probrob_plugin_demo.kernels"


def test_exercise_check_grades_the_plugin_exercise(run_probrob, tmp_path):
    listed = run_probrob("exercise", "list")
    assert listed.returncode == 0, listed.stderr
    lines = listed.stdout.splitlines()
    assert lines[0].startswith("bayes_update: ") and lines[0].endswith("(built in)")
    assert lines[-1].startswith("metropolis_resampling: Metropolis resampling") and lines[-1].endswith(f"({DEMO})")
    errors = error_lines(listed)
    assert any("'malformed' in group 'probrob.exercises'" in e and "bad_metadata/exercise.toml: key 'function'" in e
               for e in errors), errors
    assert any("the exercise 'bayes_update'" in e and "already taken (built in)" in e for e in errors)
    assert any("'not_a_package'" in e and "expected a package" in e for e in errors)

    hw = tmp_path / "hw"
    assert run_probrob("exercise", "start", "metropolis_resampling", str(hw)).returncode == 0
    stub = run_probrob("exercise", "check", "metropolis_resampling", str(hw))
    assert stub.returncode == 1 and "NotImplementedError" in stub.stdout
    (hw / "metropolis_resampling.py").write_text(
        "from probrob_plugin_demo.kernels import metropolis_resample  # noqa: F401\n")
    good = run_probrob("exercise", "check", "metropolis_resampling", str(hw), "--", "-q")
    assert good.returncode == 0, good.stdout[-2000:]
    assert " passed" in good.stdout and "failed" not in good.stdout
    # ... but the class grader gives no points for re-exporting the reference, and says so
    assert "probrob: 0/" in good.stdout and "(shortcut: imports the reference kernel" in good.stdout
    (hw / "metropolis_resampling.py").write_text(textwrap.dedent("""
        import numpy as np
        from probrob.core import check_weights

        def metropolis_resample(weights, rng, n_iterations=32, *, n=None):
            w = check_weights(weights)                  # validates, but ignores the weights
            if n_iterations < 1 or (n is not None and n < 0):
                raise ValueError("bad")
            return np.arange(w.size if n is None else n) % w.size
    """))
    wrong = run_probrob("exercise", "check", "metropolis_resampling", str(hw), "--", "-q")
    assert wrong.returncode == 1
    assert "test_counts_follow_the_weights" in wrong.stdout and "test_zero_weight_is_never_chosen" in wrong.stdout

    # the plug-in's exercise graded as a class of one: the points check printed
    points = re.search(r"probrob: (\S+) points \(partial\)", wrong.stdout)
    assert points, wrong.stdout[-500:]
    (tmp_path / "class").mkdir()
    hw.rename(tmp_path / "class" / "ann")
    graded = run_probrob("exercise", "grade", str(tmp_path / "class"), "--out", str(tmp_path / "out"),
                         "--timeout", "120", "-q")
    assert graded.returncode == 0, graded.stderr
    rows = (tmp_path / "out" / "grades.csv").read_text().splitlines()
    got, possible = points[1].split("/")
    assert rows[1].startswith(f"ann,ann,metropolis_resampling,{got},{possible},partial")


def test_using_a_broken_entry_is_one_line_and_exit_1(run_probrob, tmp_path):
    cases = [
        (("compare", "corridor", "-e", "broken_filter", "--fast", "--runs", "1"),
         f"plug-in {DEMO}: entry point 'broken_filter' in group 'probrob.estimators.corridor'"),
        (("compare", "not_a_spec", "--fast"),
         f"plug-in {MALFORMED}: entry point 'not_a_spec' in group 'probrob.scenarios'"),
        (("exercise", "start", "bad_metadata", str(tmp_path / "x")),
         f"plug-in {MALFORMED}: entry point 'malformed' in group 'probrob.exercises'"),
    ]
    for args, start in cases:
        proc = run_probrob(*args)
        assert proc.returncode == 1, (args, proc.stdout, proc.stderr)
        lines = proc.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith(f"probrob: error: {start}"), (args, proc.stderr)
        assert "Traceback" not in proc.stderr
    assert not (tmp_path / "x").exists()


@pytest.mark.sim
def test_one_off_factories_from_a_file_and_a_module_in_worker_processes(run_probrob, tmp_path):
    file_ref = f"{HERE / 'one_off_filter.py'}:make_coarse_grid"
    metrics = {}
    for jobs in ("2", "1"):
        proc = run_probrob("compare", "corridor", "-e",
                           f"{file_ref},mpf=probrob_plugin_demo.filters:make_metropolis_pf,metropolis_pf,grid",
                           "--fast", "--runs", "2", "--jobs", jobs, "--no-figures", "--json", "doc.json")
        assert proc.returncode == 0, proc.stderr[-3000:]
        assert "| make_coarse_grid |" in proc.stdout and "| mpf |" in proc.stdout
        doc = json.loads((tmp_path / "doc.json").read_text())
        assert list(doc["estimators"]) == ["make_coarse_grid", "mpf", "metropolis_pf", "grid"]
        metrics[jobs] = {n: e["metrics"] for n, e in doc["estimators"].items()}
    assert metrics["1"] == metrics["2"]       # the workers ran the same factories (and entry point)
    # the 20 cm grid of the file is another filter than the built-in 5 cm one
    assert metrics["2"]["make_coarse_grid"] != metrics["2"]["grid"]
