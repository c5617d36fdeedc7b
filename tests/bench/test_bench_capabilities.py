import importlib.util

import numpy as np
from scipy.special import logsumexp

from probrob.bench import run_benchmarks
from probrob.localization.bench import loop_belief_step, synthetic_problem
from probrob.localization.kernels import belief_step
from probrob.localization.states import Action


def test_localization_quick_document_shape():
    doc = run_benchmarks("localization", quick=True)
    names = set(doc["benchmarks"])
    assert {"localization.belief_step_fused", "localization.project_image_pair",
            "localization.pomdp_estimator_step"} <= names
    for entry in doc["benchmarks"].values():
        assert entry["value"] > 0 and entry["baseline_value"] > 0
        np.testing.assert_allclose(entry["ratio"], entry["baseline_value"] / entry["value"])


def test_loop_baseline_computes_the_fused_kernel():
    space, model, log_b, log_o = synthetic_problem(4, 4, seed=1)
    fused = belief_step(log_b, model.matrix(Action.FORWARD), log_o)
    every = np.arange(space.n_states)
    loop = loop_belief_step(log_b, model.predict_matrix(Action.FORWARD), log_o, every)  # unnormalised
    log_loop = np.log(loop) - logsumexp(np.log(loop))
    np.testing.assert_allclose(log_loop, fused, atol=1e-9)


def test_cooperative_quick_document_shape():
    doc = run_benchmarks("cooperative", quick=True)
    assert set(doc["benchmarks"]) | set(doc["skipped"]) == {
        "cooperative.icp_alignment", "cooperative.icp_alignment_with_frames",
        "cooperative.icp_iteration", "cooperative.frame_pair_preparation",
        "cooperative.icp_iteration_vs_numpy", "cooperative.icp_alignment_vs_open3d"}
    assert set(doc["skipped"]) <= {"cooperative.icp_alignment_vs_open3d"}   # open3d optional
    for entry in doc["benchmarks"].values():
        assert entry["unit"] == "ms" and entry["value"] > 0


def test_arm_quick_document_shape():
    doc = run_benchmarks("arm", quick=True)
    if importlib.util.find_spec("pybullet") is None:   # its IK is the baseline of one entry
        assert len(doc["benchmarks"]) == 4 and list(doc["skipped"]) == ["arm.ik_warm_vs_pybullet"]
    else:
        assert len(doc["benchmarks"]) == 5 and not doc["skipped"]
    for entry in doc["benchmarks"].values():
        assert entry["unit"] == "ms" and entry["value"] > 0 and entry["baseline_value"] > 0
