"""``probrob bench tracking --quick``: the document has every row, ratios are consistent."""

import numpy as np

from probrob.bench import bench_table, run_benchmarks
from probrob.tracking.bench import STAGES


def test_tracking_quick_document_shape():
    doc = run_benchmarks("tracking", quick=True)
    names = set(doc["benchmarks"])
    assert {"tracking.rbpf_step_single_view", "tracking.rbpf_step_multi_view",
            "tracking.rbpf_step_three_views",
            "tracking.rbpf_step_vs_reference", "tracking.histogram_blur",
            "tracking.histogram_blur_vs_opencv",
            "tracking.codebook_build", "tracking.codebook_memory"} <= names
    assert {f"tracking.rbpf_stage_{s}" for s in STAGES} <= names and not doc["skipped"]
    for entry in doc["benchmarks"].values():
        assert entry["baseline_value"] > 0 and entry["value"] >= 0
        if entry["value"] > 0:
            np.testing.assert_allclose(entry["ratio"], entry["baseline_value"] / entry["value"])
    single = doc["benchmarks"]["tracking.rbpf_step_single_view"]
    assert "steps/s" in single["description"] and "breakdown" in single["description"]
    assert "tracking.rbpf_stage_blur" in bench_table(doc)
