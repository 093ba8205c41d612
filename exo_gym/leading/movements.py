"""The person's own movements: goal-directed reaches and activities of daily living (ADL), drawn per episode.

A movement is a target posture drawn uniformly from a joint-angle box (below), turned into a hand target by the
person's own forward kinematics (``exo_gym.leading.arm_alone.ArmAlone.hand``), reached along a minimum-jerk hand
path (``exo_gym.leading.min_jerk``) in a movement time drawn from the healthy ADL sub-movement times, then held for a
pause. An episode is a sequence of ``n_movements`` movements from the rest posture, the last one back to rest.

The boxes are the sources' ranges in this model's joints (the exo's seven motions, in its order and signs: shoulder
flexion, abduction (to −y, outward), humeral rotation (+ external), elbow flexion, forearm supination, wrist
flexion, ulnar deviation; degrees), intersected with the exo's and the person's joint ranges less a 5° margin:

| kind               | box (deg), the sources'                                                             |
|--------------------|-------------------------------------------------------------------------------------|
| rest               | flexion 10–30, abduction 5–15, elbow 80–100: forearm resting forward (stated)       |
| front              | flexion 40–70, abduction 0–20, elbow 20–60: a reach to 0.6–1.0 arm length in front  |
|                    | (Vandenberghe et al. 2010, targets "at arm length")                                 |
| mouth              | flexion 5–45, abduction 5–35, internal rotation 5–25, elbow 110–130 (Safaee-Rad et  |
|                    | al. 1990; elbow 70–130 over the feeding task, ≥ 110 at the mouth)                  |
| shelf              | flexion 90–120, abduction 0–30, elbow 20–60 (Namdari et al. 2012: 121 ± 7° flexion) |
| head               | flexion 90–120, abduction 20–50, elbow 120–135 (Inagaki et al. 2025: elevation      |
|                    | 105 ± 15°, elbow 128 ± 6° in hair washing)                                          |
| opposite_shoulder  | flexion 60–100, abduction −10–0, internal rotation 30–60, elbow 100–130 (cross-body |
|                    | adduction 116 ± 9°, Namdari 2012; plane angle up to 105°, Gates et al. 2016)        |

Every box keeps the forearm within −30…30° and the wrist within ±10° (Gates et al. 2016: forearm −53…13°, wrist
−40…38°, the ADL minimum ranges; a small wrist box keeps the hand point's targets the shoulder's and elbow's).

Movement times: U(0.9, 1.4) s (de los Reyes-Guzmán et al. 2010, J. NeuroEng. Rehabil. 7:41, Table 2: healthy
sub-movements of drinking 0.91–1.42 s; peak hand speeds 0.63–0.72 m/s), × ``mt_scale`` (1 for a healthy person;
U(1.5, 2.5) proposed for an impaired one: the C6 group's 2.5× reach time, same table, and DeJong et al. 2012's
"paretic fast ≈ healthy preferred"). Pauses: U(0.3, 1.0) s (stated: a hold shorter than the drinking phase's
1.37 s of the same table, so the default five movements fit a 10 s episode on average).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

MOVEMENT_BOXES_DEG: dict[str, tuple[tuple[float, float], ...]] = {
    #          flexion      abduction   hum. rotation  elbow        supination   wrist fl.    deviation
    "rest": ((10, 30), (5, 15), (-10, 10), (80, 100), (-20, 0), (-10, 10), (-5, 5)),
    "front": ((40, 70), (0, 20), (-10, 10), (20, 60), (-30, 0), (-10, 10), (-5, 5)),
    "mouth": ((5, 45), (5, 35), (-25, -5), (110, 130), (-30, 30), (-10, 10), (-5, 10)),
    "shelf": ((90, 120), (0, 30), (-10, 20), (20, 60), (-30, 0), (-10, 10), (-5, 5)),
    "head": ((90, 120), (20, 50), (-10, 20), (120, 135), (-30, 0), (-10, 10), (-5, 5)),
    "opposite_shoulder": ((60, 100), (-10, 0), (-60, -30), (100, 130), (-30, 0), (-10, 10), (-5, 5)),
}
"""Joint-angle boxes (deg) per movement kind, in the exo's joint order (see the module table and its sources)."""
MOVEMENT_KINDS = tuple(k for k in MOVEMENT_BOXES_DEG if k != "rest")
"""The targets a sequence draws from (``rest`` is the start and the last movement's target)."""
JOINT_MARGIN_DEG = 5.0
"""Targets keep this far from the exo's and the person's joint limits."""


@dataclass(frozen=True)
class MovementRanges:
    """The options of the person's movements (``human_options`` of the leading envs)."""

    movements: tuple[str, ...] = MOVEMENT_KINDS
    n_movements: int = 5  # the last one back to rest
    movement_time: tuple[float, float] = (0.9, 1.4)  # s, healthy ADL sub-movements (de los Reyes-Guzmán 2010)
    mt_scale: tuple[float, float] = (1.0, 1.0)  # × the movement time (impaired: (1.5, 2.5))
    pause: tuple[float, float] = (0.3, 1.0)  # s, hold after each movement
    start_pause: tuple[float, float] = (0.2, 0.5)  # s at rest before the first movement

    def __post_init__(self) -> None:
        bad = [m for m in self.movements if m not in MOVEMENT_KINDS]
        if bad or not self.movements:
            raise ValueError(f"human option movements must be a non-empty subset of {MOVEMENT_KINDS}, got {bad}")
        if isinstance(self.n_movements, bool) or not isinstance(self.n_movements, int) or self.n_movements < 1:
            raise ValueError(f"human option n_movements must be an integer >= 1, got {self.n_movements!r}")
        for name in ("movement_time", "mt_scale", "pause", "start_pause"):
            lo, hi = getattr(self, name)
            if not (np.isfinite(lo) and np.isfinite(hi) and 0.0 <= lo <= hi):
                raise ValueError(f"human option {name} must be (lo, hi) with 0 <= lo <= hi, got {(lo, hi)}")
        if self.movement_time[0] <= 0.0 or self.mt_scale[0] <= 0.0:
            raise ValueError("human options movement_time and mt_scale must be > 0")


@dataclass
class MovementPlan:
    """One episode's movements: the kinds, target postures (rad, (m, 7)), start times, durations (s) and the rest
    posture the episode starts in; ``hand_targets`` (m, 3) are filled in by the person's forward kinematics."""

    rest: np.ndarray
    kinds: list[str] = field(default_factory=list)
    postures: np.ndarray = field(default_factory=lambda: np.zeros((0, 7)))
    starts: np.ndarray = field(default_factory=lambda: np.zeros(0))
    durations: np.ndarray = field(default_factory=lambda: np.zeros(0))
    hand_targets: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))

    @property
    def end_time(self) -> float:
        """When the last movement ends (s)."""
        return float(self.starts[-1] + self.durations[-1]) if len(self.starts) else 0.0


def joint_box(kind: str, lower: np.ndarray, upper: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The box (lo, hi) in rad of ``kind`` intersected with [lower, upper] less ``JOINT_MARGIN_DEG``."""
    box = np.radians(np.asarray(MOVEMENT_BOXES_DEG[kind], dtype=float))
    m = np.radians(JOINT_MARGIN_DEG)
    lo = np.maximum(box[:, 0], lower + m)
    hi = np.minimum(box[:, 1], upper - m)
    return lo, np.maximum(hi, lo)


def draw_posture(rng: np.random.Generator, kind: str, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """A posture (7,) uniform in ``kind``'s box."""
    lo, hi = joint_box(kind, lower, upper)
    return rng.uniform(lo, hi)


def draw_plan(
    rng: np.random.Generator, r: MovementRanges, lower: np.ndarray, upper: np.ndarray, time_scale: float = 1.0
) -> MovementPlan:
    """Draw an episode's movements (every draw from ``rng``, in this order): the rest posture, the start pause, the
    time scale (once per episode; × ``time_scale``, the weak condition's), then per movement its kind (the last:
    ``rest``), posture, movement time and pause."""
    plan = MovementPlan(rest=draw_posture(rng, "rest", lower, upper))
    t = float(rng.uniform(*r.start_pause))
    scale = float(rng.uniform(*r.mt_scale)) * float(time_scale)
    postures, starts, durations = [], [], []
    for i in range(r.n_movements):
        last = i == r.n_movements - 1 and r.n_movements > 1
        kind = "rest" if last else str(r.movements[int(rng.integers(len(r.movements)))])
        plan.kinds.append(kind)
        postures.append(draw_posture(rng, kind, lower, upper))
        duration = float(rng.uniform(*r.movement_time)) * scale
        starts.append(t)
        durations.append(duration)
        t += duration + float(rng.uniform(*r.pause))
    plan.postures, plan.starts, plan.durations = np.array(postures), np.array(starts), np.array(durations)
    return plan
