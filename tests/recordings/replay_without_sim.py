"""Replay recordings with pybullet and probrob.sim made unimportable; write the documents.

``python replay_without_sim.py OUT.json SCENARIO=DIR ...`` (run by the tests in a child
process): every ``import pybullet`` or ``import probrob.sim...`` raises ImportError, so a
replay that needs the simulator fails here.
"""

import importlib.abc
import json
import sys


class NoSimulator(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name == "pybullet" or name.startswith("pybullet.") or name == "probrob.sim" \
                or name.startswith("probrob.sim."):
            raise ImportError(f"{name} is blocked: a replay must not need the simulator")
        return None


sys.meta_path.insert(0, NoSimulator())

if __name__ == "__main__":
    from probrob.experiments.results import to_jsonable
    from probrob.recordings import compare_recorded

    out = {}
    for item in sys.argv[2:]:
        scenario, _, folder = item.partition("=")
        out[scenario] = to_jsonable(compare_recorded(scenario, folder))
    leaked = sorted(m for m in sys.modules if m == "pybullet" or m.startswith("probrob.sim"))
    out["__modules__"] = leaked
    with open(sys.argv[1], "w", encoding="utf-8") as fh:
        json.dump(out, fh)
