"""Recordings of ``recovery_nbv``: the approach, and the view after every candidate move.

The next-best-view comparison is closed-loop: each strategy chooses a camera move from the
tracker's belief and sees the view from where it moved. But it chooses once per run, among a
finite set of candidate moves (:func:`~probrob.sim.tracking.nbv.orbit_candidates`, 12 in fast
mode, 20 in full), and every strategy moves from the same state with the same noise seed.
So a run is recorded as the approach (observations, controls, the robot's odometry) and the
control and view of *every* candidate move; any strategy's choice is then one of the
recorded views, and the replay gives the live metrics bit for bit.

The candidates are placed about the object as the built-in filter estimates it, so the
recording holds that filter's runs: the replay checks that its estimate, from which the
candidates were placed, is the recorded one.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator

import numpy as np

from probrob.recordings.codec import RecordingError
from probrob.recordings.layout import write_episode

#: The run hook whose runs this module records.
RUN_HOOK = "probrob.experiments.nbv:compare_nbv"


def _seed_key(seed: np.random.SeedSequence) -> dict:
    return {"entropy": int(seed.entropy), "spawn_key": [int(k) for k in seed.spawn_key]}


class RecordingViews:
    """:class:`~probrob.experiments.nbv.LiveViews` keeping what :func:`score_nbv` asks of it;
    at the first move it executes every candidate (with that move's seed)."""

    def __init__(self, live: Any):
        self.live = live
        for name in ("first_observation", "prior", "crop_size_m", "min_object_pixels",
                     "object_name", "object_index", "robot_camera"):
            setattr(self, name, getattr(live, name))
        self.controls: list = []
        self.observations: list = []
        self.truths = [np.asarray(live.last_info["truth"], dtype=np.float64)]
        self.moves: list | None = None

    @property
    def last_info(self) -> dict:
        return self.live.last_info

    def models(self) -> tuple:
        self.codebook_encoder = self.live.models()
        return self.codebook_encoder

    def approach(self) -> Iterator[tuple[Any, Any]]:
        for control, obs in self.live.approach():
            self.controls.append(control)
            self.observations.append(obs)
            self.truths.append(np.asarray(self.live.last_info["truth"], dtype=np.float64))
            yield control, obs

    def calibrate(self, encoder: Any, codebook: Any, rng: Any) -> dict:
        self.calibration = self.live.calibrate(encoder, codebook, rng)
        return self.calibration

    def candidates(self, T_w_cr: np.ndarray, translation_mean: Any, profile: Any) -> list:
        self.translation_mean = np.array(translation_mean, dtype=np.float64)
        self.candidate_list = self.live.candidates(T_w_cr, translation_mean, profile)
        return self.candidate_list

    def execute(self, index: int, candidate: Any, seed: Any) -> Any:
        if self.moves is None:
            self.move_seed = _seed_key(seed)
            self.moves = [self.live.execute(j, c, seed) for j, c in enumerate(self.candidate_list)]
        if _seed_key(seed) != self.move_seed:
            raise ValueError("record: the strategies' moves must share one noise seed")
        return self.moves[index]

    def model_points(self) -> np.ndarray:
        self.points = self.live.model_points()
        return self.points

    def write(self, out: Path, run: int, seed: int, strategies: list[str]) -> dict[str, Any]:
        """Write the run as episode ``run`` of the recording in ``out``."""
        info = self.live.last_info
        episode = {"first_observation": self.first_observation, "controls": self.controls,
                   "observations": self.observations, "truth": np.vstack(self.truths)}
        facts = {"models": self.codebook_encoder, "crop_size_m": self.crop_size_m,
                 "min_object_pixels": self.min_object_pixels, "robot_camera": self.robot_camera,
                 "object_name": self.object_name, "object_index": self.object_index}
        extra = {"T_world_camera_odometry": np.asarray(info["T_world_camera_odometry"]),
                 "calibration": self.calibration, "translation_mean": self.translation_mean,
                 "candidates": self.candidate_list, "move_seed": self.move_seed,
                 "move_controls": [m.control for m in self.moves],
                 "move_observations": [m.observation for m in self.moves]}
        extra_truth = {"model_points": self.points,
                       "move_truth": [np.asarray(m.truth, dtype=np.float64) for m in self.moves],
                       "move_object_pixels": [dict(m.object_pixels) for m in self.moves]}
        world_path = str(self.live.sc.world_path)
        return write_episode(out, run, seed, world_path, episode, {"values": facts, "calls": {}},
                             self.prior, None, None, strategies, extra, extra_truth)


@dataclass(frozen=True)
class RecordedMove:
    """A recorded candidate move: what :func:`score_nbv` reads of a ``MoveResult``."""

    control: Any
    observation: Any
    truth: np.ndarray
    object_pixels: dict


class RecordedViews:
    """The views of one recorded run, as :func:`score_nbv` asks for them (no simulator)."""

    def __init__(self, episode: dict, label: str):
        facts, extra, truth = episode["models"]["values"], episode["extra"], episode["extra_truth"]
        if not isinstance(extra, dict) or not isinstance(truth, dict):
            raise RecordingError(f"{label}: field extra: a recovery_nbv episode needs the "
                                 "candidate moves' views (extra, in episode.json and truth.json)")
        ep = episode["episode"]
        for key in ("crop_size_m", "min_object_pixels", "robot_camera", "object_name",
                    "object_index"):
            setattr(self, key, facts[key])
        self._models, self.label = facts["models"], label
        self.first_observation, self.prior = ep["first_observation"], episode["prior"]
        self._steps = list(zip(ep["controls"], ep["observations"]))
        self.last_info = {"truth": ep["truth"][-1],
                          "T_world_camera_odometry": extra["T_world_camera_odometry"]}
        self._extra, self._truth = extra, truth

    def models(self) -> tuple:
        return self._models

    def approach(self) -> Iterator[tuple[Any, Any]]:
        yield from self._steps

    def calibrate(self, encoder: Any, codebook: Any, rng: Any) -> dict:
        return self._extra["calibration"]

    def candidates(self, T_w_cr: np.ndarray, translation_mean: Any, profile: Any) -> list:
        if not np.array_equal(np.asarray(translation_mean, dtype=np.float64),
                              self._extra["translation_mean"]):
            raise RecordingError(f"{self.label}: field extra.translation_mean: the filter's "
                                 "estimate differs from the one the candidates were placed about")
        return self._extra["candidates"]

    def execute(self, index: int, candidate: Any, seed: Any) -> RecordedMove:
        if _seed_key(seed) != self._extra["move_seed"]:
            raise RecordingError(f"{self.label}: field extra.move_seed: the move's seed differs "
                                 "from the recorded one")
        x, t = self._extra, self._truth
        return RecordedMove(x["move_controls"][index], x["move_observations"][index],
                            t["move_truth"][index], t["move_object_pixels"][index])

    def model_points(self) -> np.ndarray:
        return self._truth["model_points"]


def record_nbv_run(spec: Any, run: int, run_seed: np.random.SeedSequence, world: str | None,
                   options: Any, profile: Any, strategies: list[str], out: Path) -> dict[str, Any]:
    """Record run ``run`` of ``recovery_nbv`` (every candidate's view) into ``out``."""
    import time

    from threadpoolctl import threadpool_limits

    from probrob.experiments.nbv import STRATEGIES, LiveViews, score_nbv
    from probrob.experiments.runner import scenario_seed

    start = time.perf_counter()
    with threadpool_limits(1):               # as run_nbv_episode: the codebook's PCA fit
        live = LiveViews(run, run_seed, world, options, profile)
        try:
            views = RecordingViews(live)
            score_nbv(run, run_seed, views, profile, STRATEGIES)
            written = views.write(out, run, scenario_seed(run_seed), strategies)
        finally:
            live.close()
    written["seconds"] = time.perf_counter() - start
    written["world_path"] = str(live.sc.world_path)
    written["objects"] = list(live.objects)
    return written


def replay_nbv_run(episode: dict, label: str, run: int, run_seed: np.random.SeedSequence,
                   profile: Any, strategies: tuple) -> dict[str, Any]:
    """Run ``run`` of a recording (its decoded ``episode``): :func:`score_nbv` on its views."""
    from threadpoolctl import threadpool_limits

    from probrob.experiments.nbv import score_nbv

    views = RecordedViews(episode, label)
    with threadpool_limits(1):
        return score_nbv(run, run_seed, views, profile, strategies)
