import subprocess
import sys

import numpy as np

from probrob.localization import bench


def test_bench_functions_run_and_agree_with_the_loop():
    results = bench.bench_belief_step(rows=6, cols=5, repeat=2, loop_states=100)
    assert [r.name for r in results] == ["belief_step_linear", "belief_step_fused",
                                         "belief_predict_update", "sparse_matvec_only"]
    for r in results:
        assert r.value > 0 and r.baseline > 0 and r.unit == "ms"
        assert r.ratio == r.baseline / r.value and r.info["n_states"] == 240
    proj = bench.bench_projection(image_shape=(12, 16), n_components=5, n_states=10, repeat=2)
    assert {r.name for r in proj} == {"project_image_pair", "distances_image_pair"}
    step, vs_log = bench.bench_estimator_step(rows=4, cols=3, n_components=4,
                                              image_shape=(6, 8), repeat=2)
    assert step.info["n_states"] == 96 and step.value > 0
    assert vs_log.name == "pomdp_estimator_step_vs_log_space" and vs_log.baseline > 0
    # the loop baseline computes the same step as the kernel it is timed against
    space, model, log_b, log_o = bench.synthetic_problem(4, 3)
    loop = bench.loop_belief_step(log_b, model.predict_matrix("forward"), log_o)
    fused = bench.belief_step(log_b, model.matrix("forward"), log_o)
    np.testing.assert_allclose(np.exp(fused), loop / loop.sum(), atol=1e-12)
    linear = bench.belief_step_linear(np.exp(log_b), model.matrix("forward"), np.exp(log_o))
    np.testing.assert_allclose(linear, loop / loop.sum(), atol=1e-12)


def test_localization_imports_neither_pybullet_nor_matplotlib():
    code = ("import sys, probrob.localization, probrob.localization.bench; "
            "bad = [m for m in ('pybullet', 'matplotlib') if m in sys.modules]; "
            "assert not bad, bad")
    subprocess.run([sys.executable, "-c", code], check=True)
