"""probrob bench sim: the soak entries' document, and that the measurement sees a leak."""

import numpy as np
import pytest

from probrob.bench import run_benchmarks
from probrob.bench.sim import _result, soak


def test_sim_quick_document_shape():
    doc = run_benchmarks("sim", quick=True)
    assert set(doc["benchmarks"]) == {"sim.soak_renders", "sim.soak_world_open_close"}
    for entry in doc["benchmarks"].values():
        assert entry["unit"] == "MB" and entry["value"] > 50 and entry["baseline_value"] > 50
        np.testing.assert_allclose(entry["ratio"], entry["baseline_value"] / entry["value"])
        assert "limit +5 %" in entry["description"]
    assert doc["benchmarks"]["sim.soak_renders"]["description"].startswith("100 renders")


#: Run in a fresh interpreter: in the test session's process, freed memory of earlier tests
#: is reused without raising the resident size, so a kept 4 MB a step may not show.
_LEAK_PROBE = """
import numpy as np
from probrob.bench.sim import soak
kept = []
early, final, _ = soak(lambda: kept.append(np.ones(2**20 // 8 * 4)), 40)   # 4 MB a step
flat_early, flat_final, _ = soak(lambda: np.ones(2**20), 40)               # freed each step
print(early, final, flat_early, flat_final)
"""


def test_soak_sees_memory_that_is_kept():
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-c", _LEAK_PROBE], capture_output=True, text=True,
                         check=True, timeout=300).stdout.split()
    early, final, flat_early, flat_final = map(float, out[-4:])
    assert final - early > 0.8 * 36 * 4
    assert "GROWING" in _result("steps", 40, early, final, 1.0).description
    assert abs(flat_final - flat_early) < 0.05 * flat_early
    assert "flat" in _result("steps", 40, flat_early, flat_final, 1.0).description


def test_soak_refuses_no_steps():
    with pytest.raises(ValueError, match="n: expected a positive"):
        soak(lambda: None, 0)
