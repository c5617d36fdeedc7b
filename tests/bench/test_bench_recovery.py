"""probrob bench recovery: registered, and its document says both paths agreed bit for bit."""

import pytest

from probrob.bench import list_benchmarks, run_benchmarks


def test_recovery_benchmark_registered():
    assert "image_recognition_indicators" in list_benchmarks()["recovery"]


@pytest.mark.slow
def test_recovery_quick_document():
    doc = run_benchmarks("recovery", quick=True)
    b = doc["benchmarks"]["recovery.image_recognition_indicators"]
    assert b["unit"] == "ms" and b["value"] > 0 and b["baseline_value"] > 0
    assert "bit for bit" in b["description"] and "CPU" in b["description"]
