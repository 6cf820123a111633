"""How close is a corpus to real motion capture? Gait, secondary motion, pose and coverage statistics.

:func:`realism_report` compares two sets of SMPL-22 joint clips (metres, Y up, 20 fps), each
grouped by what they show (``walk``, ``wave``, ``raise``, ``stand``), on the statistics that
separate a rig from a person:

* gait, on walks: speed, within-stride speed variation (coefficient of variation of the pelvis's
  horizontal speed), lateral sway (half the p5-p95 range of the pelvis's sideways offset from its
  1 s moving-average path), vertical bob, cadence, shoulder-versus-hip twist range, peak swing
  knee flexion, knee jerk (p95 of the third derivative of knee positions) and ankle p95 speed;
* secondary motion, during arm actions: p95 speed of the pelvis, spine and head;
* shape spread: the spread (std) of the peak wrist height over waves and raises;
* the standing pose: mean per-joint distance between the two sets' mean standing poses, in the
  body frame (pelvis at the origin, facing +Z), from the still frames at the start of arm
  actions (reference) and idles (corpus): :func:`still_lead`;
* coverage: the mean distance (mean joint error, body frame) from a sample of reference frames
  to the nearest frame of the other set, against the nearest frame of the reference's *other*
  clips.

Pose and coverage are measured with the reference retargeted onto the corpus's skeleton
(:func:`~seqmotion.representation.uniform_skeleton`, HumanML3D's step: bone directions kept,
lengths the target's), so that they compare motion, not bodies; and again, as extra rows, on
the performers' own proportions (the Bandai actors' heads sit 13 cm lower over the pelvis than
the target skeleton's, which alone is most of their distance to any corpus frame).

Each statistic is reported with the reference's value, the corpus's and their ratio, and
whether the corpus's value is within 25% of the reference (or inside the reference clips'
p10-p90 range when the statistic is per clip).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping, Sequence

import numpy as np

from seqmotion import skeleton as sk
from seqmotion.data import SequentialSample
from seqmotion.data.labels import BodyState, Direction, SegmentLabel
from seqmotion.errors import InputError
from seqmotion.evaluation.label_following import heading_angles
from seqmotion.representation import features_to_joints, joints_to_features, uniform_skeleton

_J = sk.JOINT_INDEX
FPS = sk.FPS
GROUPS = ("walk", "wave", "raise", "stand")
STANDING_POSE_TARGET_CM = 2.0
# Headline statistics: (key, label, unit, group).
HEADLINE = (
    ("speed_cv", "within-stride pelvis speed CV", "", "walk"),
    ("sway_cm", "lateral sway", "cm", "walk"),
    ("twist_deg", "shoulder-vs-hip twist range", "°", "walk"),
    ("knee_flexion_deg", "peak swing knee flexion", "°", "walk"),
    ("knee_jerk", "knee jerk p95", "m/s³", "walk"),
    ("ankle_speed", "ankle speed p95", "m/s", "walk"),
    ("secondary_speed", "pelvis/spine/head speed p95 during arm actions", "m/s", "arm"),
    ("wrist_peak_spread_m", "spread of the peak wrist height (std)", "m", "arm"),
    ("standing_pose_cm", "standing pose difference per joint", "cm", "stand"),
    ("nearest_frame_ratio", "nearest-frame distance, reference->corpus / reference->reference", "", "all"),
)
_LABEL_OF = {key: (label, unit) for key, label, unit, _ in HEADLINE}


def _horizontal_speed(points: np.ndarray) -> np.ndarray:
    return np.linalg.norm(np.diff(points[:, [0, 2]], axis=0), axis=-1) * FPS


def _moving_average(values: np.ndarray, window: int) -> np.ndarray:
    window = max(1, min(window, len(values)))
    kernel = np.ones(window) / window
    padded = np.pad(values, ((window // 2, window - 1 - window // 2), (0, 0)), mode="edge")
    return np.stack([np.convolve(padded[:, d], kernel, mode="valid") for d in range(values.shape[1])], axis=-1)


def body_frame(joints: np.ndarray) -> np.ndarray:
    """Joints relative to the pelvis, each frame rotated to face +Z (T, 22, 3)."""
    heading = heading_angles(joints)
    rel = joints - joints[:, :1]
    cos, sin = np.cos(heading)[:, None], np.sin(heading)[:, None]
    return np.stack((cos * rel[..., 0] - sin * rel[..., 2], rel[..., 1], sin * rel[..., 0] + cos * rel[..., 2]), -1)


def gait_statistics(joints: np.ndarray) -> dict[str, float]:
    """Per-clip gait statistics of a walk (T, 22, 3) at 20 fps (see the module docstring)."""
    if len(joints) < 2 * FPS:
        raise InputError(f"a walk needs at least 2 s of frames, got {len(joints)}")
    pelvis = joints[:, _J["pelvis"]]
    speed = _horizontal_speed(pelvis)
    moving = speed > 0.3 * max(float(np.median(speed)), 1e-6)
    speed = speed[moving] if moving.sum() > FPS else speed
    path = _moving_average(pelvis[:, [0, 2]], FPS)
    heading = np.gradient(path, axis=0)
    heading /= np.maximum(np.linalg.norm(heading, axis=-1, keepdims=True), 1e-9)
    offset = pelvis[:, [0, 2]] - path
    lateral = offset[:, 0] * heading[:, 1] - offset[:, 1] * heading[:, 0]
    height = pelvis[:, 1] - _moving_average(pelvis[:, 1:2], FPS)[:, 0]
    hips = joints[:, _J["left_hip"]] - joints[:, _J["right_hip"]]
    shoulders = joints[:, _J["left_shoulder"]] - joints[:, _J["right_shoulder"]]
    twist = np.degrees(np.angle(np.exp(1j * (np.arctan2(shoulders[:, 2], shoulders[:, 0])
                                              - np.arctan2(hips[:, 2], hips[:, 0])))))
    flexion, jerk, ankle = [], [], []
    feet_lift = []
    for side in ("left", "right"):
        hip, knee, foot = (joints[:, _J[f"{side}_{j}"]] for j in ("hip", "knee", "ankle"))
        thigh, shin = hip - knee, foot - knee
        cosine = np.sum(thigh * shin, -1) / np.maximum(np.linalg.norm(thigh, axis=-1) * np.linalg.norm(shin, axis=-1),
                                                       1e-9)
        flexion.append(180.0 - np.degrees(np.arccos(np.clip(cosine, -1.0, 1.0))))
        jerk.append(np.linalg.norm(np.diff(knee, n=3, axis=0), axis=-1) * FPS**3)
        ankle.append(np.linalg.norm(np.diff(foot, axis=0), axis=-1) * FPS)
        feet_lift.append(joints[:, _J[f"{side}_ankle"], 1])
    # Steps: a foot's height crosses its median upward, counted over both feet.
    steps = sum(int(np.sum(np.diff((h > np.median(h)).astype(int)) == 1)) for h in feet_lift)
    minutes = len(joints) / FPS / 60.0
    return {
        "speed": float(np.mean(speed)),
        "speed_cv": float(np.std(speed) / max(np.mean(speed), 1e-9)),
        "sway_cm": float(50.0 * (np.percentile(lateral, 95) - np.percentile(lateral, 5))),
        "bob_cm": float(50.0 * (np.percentile(height, 95) - np.percentile(height, 5)) * 2.0),
        "cadence": steps / minutes,
        "twist_deg": float(np.percentile(twist, 95) - np.percentile(twist, 5)),
        "knee_flexion_deg": float(np.percentile(np.concatenate(flexion), 99)),
        "knee_jerk": float(np.percentile(np.concatenate(jerk), 95)),
        "ankle_speed": float(np.percentile(np.concatenate(ankle), 95)),
    }


def arm_statistics(joints: np.ndarray) -> dict[str, float]:
    """Secondary motion and peak wrist height of an arm action (T, 22, 3)."""
    trunk = [joints[:, _J[name]] for name in ("pelvis", "spine3", "head")]
    speeds = np.concatenate([np.linalg.norm(np.diff(p, axis=0), axis=-1) * FPS for p in trunk])
    wrists = np.maximum(joints[:, _J["left_wrist"], 1], joints[:, _J["right_wrist"], 1])
    return {"secondary_speed": float(np.percentile(speeds, 95)), "wrist_peak_m": float(wrists.max())}


def _mean_standing_pose(clips: Sequence[np.ndarray]) -> np.ndarray:
    return np.mean(np.concatenate([body_frame(c) for c in clips]), axis=0)


def _nearest_distances(queries: np.ndarray, pool: np.ndarray, chunk: int = 512) -> np.ndarray:
    """For each query pose (N, 22, 3), the mean joint error to the nearest pose of ``pool`` (M, 22, 3)."""
    flat_pool = pool.reshape(len(pool), -1)
    out = np.empty(len(queries))
    for first in range(0, len(queries), chunk):
        q = queries[first:first + chunk].reshape(-1, 1, sk.NUM_JOINTS, 3)
        best = np.full(len(q), np.inf)
        for start in range(0, len(flat_pool), 4096):
            p = flat_pool[start:start + 4096].reshape(1, -1, sk.NUM_JOINTS, 3)
            best = np.minimum(best, np.linalg.norm(q - p, axis=-1).mean(-1).min(axis=1))
        out[first:first + len(q)] = best
    return out


@dataclasses.dataclass(frozen=True)
class RealismRow:
    key: str
    label: str
    unit: str
    reference: float
    corpus: float
    reference_p10: float | None = None
    reference_p90: float | None = None
    max_ratio: float | None = None  # a one-sided target instead of "within 25%"
    max_value: float | None = None  # a one-sided target on the corpus's own value

    @property
    def ratio(self) -> float:
        return self.corpus / self.reference if self.reference else float("nan")

    @property
    def close(self) -> bool:
        """Within 25% of the reference, or inside its clips' p10-p90 range (or under ``max_ratio``)."""
        if self.max_ratio is not None:
            return bool(self.ratio <= self.max_ratio)
        if self.max_value is not None:
            return bool(self.corpus <= self.max_value)
        inside = (self.reference_p10 is not None and self.reference_p90 is not None
                  and self.reference_p10 <= self.corpus <= self.reference_p90)
        return bool(abs(self.ratio - 1.0) <= 0.25 or inside)


def _per_clip(clips: Sequence[np.ndarray], fn: Callable[[np.ndarray], dict[str, float]], key: str) -> np.ndarray:
    return np.array([fn(c)[key] for c in clips])


def realism_report(reference: Mapping[str, Sequence[np.ndarray]], corpus: Mapping[str, Sequence[np.ndarray]],
                   frames_per_set: int = 2000, seed: int = 0) -> list[RealismRow]:
    """Rows of reference and corpus statistics (see the module docstring), headline ones first.

    ``reference`` and ``corpus`` map a group of :data:`GROUPS` to clips (T, 22, 3); a group
    missing on either side skips its rows. ``frames_per_set`` reference frames (drawn with
    ``seed``) are matched for the coverage rows.
    """
    rows: list[RealismRow] = []
    def add(key: str, ref_values: np.ndarray, corpus_values: np.ndarray, label: str | None = None,
            unit: str | None = None) -> None:
        name, units = _LABEL_OF.get(key, (label or key, unit or ""))
        rows.append(RealismRow(key, name, units, float(np.mean(ref_values)), float(np.mean(corpus_values)),
                               float(np.percentile(ref_values, 10)), float(np.percentile(ref_values, 90))))

    walks_ref = [c for c in reference.get("walk", ()) if len(c) >= 2 * FPS]
    walks_corpus = [c for c in corpus.get("walk", ()) if len(c) >= 2 * FPS]
    if walks_ref and walks_corpus:
        for key in ("speed_cv", "sway_cm", "twist_deg", "knee_flexion_deg", "knee_jerk", "ankle_speed"):
            add(key, _per_clip(walks_ref, gait_statistics, key), _per_clip(walks_corpus, gait_statistics, key))
        for key, label, unit in (("speed", "walking speed", "m/s"), ("cadence", "cadence", "steps/min"),
                                 ("bob_cm", "vertical bob", "cm")):
            add(key, _per_clip(walks_ref, gait_statistics, key), _per_clip(walks_corpus, gait_statistics, key),
                label, unit)
    arms_ref = [*reference.get("wave", ()), *reference.get("raise", ())]
    arms_corpus = [*corpus.get("wave", ()), *corpus.get("raise", ())]
    if arms_ref and arms_corpus:
        add("secondary_speed", _per_clip(arms_ref, arm_statistics, "secondary_speed"),
            _per_clip(arms_corpus, arm_statistics, "secondary_speed"))
        ref_peaks = _per_clip(arms_ref, arm_statistics, "wrist_peak_m")
        corpus_peaks = _per_clip(arms_corpus, arm_statistics, "wrist_peak_m")
        rows.append(RealismRow("wrist_peak_spread_m", *_LABEL_OF["wrist_peak_spread_m"], float(np.std(ref_peaks)),
                               float(np.std(corpus_peaks))))
    # Pose and coverage twice: with the reference retargeted onto the corpus's skeleton (headline:
    # HumanML3D-format data, the corpus included, all live on one skeleton, and real motion is
    # retargeted onto it before a model sees it), and with the performers' own proportions.
    on_target = {group: [uniform_skeleton(c) for c in clips] for group, clips in reference.items()}
    rows += _pose_and_coverage_rows(on_target, corpus, frames_per_set, seed, "")
    rows += _pose_and_coverage_rows(reference, corpus, frames_per_set, seed, OWN_PROPORTIONS)
    return rows


# Key suffix (and label note) of the rows measured on the reference performers' own proportions.
OWN_PROPORTIONS = "_own_proportions"


def _pose_and_coverage_rows(reference: Mapping[str, Sequence[np.ndarray]], corpus: Mapping[str, Sequence[np.ndarray]],
                            frames_per_set: int, seed: int, suffix: str) -> list[RealismRow]:
    rows: list[RealismRow] = []
    note = " (reference on its own proportions)" if suffix else ""
    if reference.get("stand") and corpus.get("stand"):
        difference = np.linalg.norm(_mean_standing_pose(reference["stand"]) - _mean_standing_pose(corpus["stand"]),
                                    axis=-1).mean()
        # The reference's own spread: half the clips' mean pose against the other half's.
        halves = list(reference["stand"])
        own = (np.linalg.norm(_mean_standing_pose(halves[::2]) - _mean_standing_pose(halves[1::2]), axis=-1).mean()
               if len(halves) > 1 else 0.0)
        # The reference column is its own split-half difference; the target is a pose within 2 cm per joint.
        label, unit = _LABEL_OF["standing_pose_cm"]
        rows.append(RealismRow("standing_pose_cm" + suffix, label + note, unit, float(100 * own),
                               float(100 * difference), max_value=STANDING_POSE_TARGET_CM))
    ref_clips = [c for group in GROUPS for c in reference.get(group, ())]
    corpus_clips = [c for group in GROUPS for c in corpus.get(group, ())]
    if len(ref_clips) > 1 and corpus_clips:
        rng = np.random.default_rng(seed)
        bodies = [body_frame(c) for c in ref_clips]
        owner = np.concatenate([np.full(len(b), k) for k, b in enumerate(bodies)])
        poses = np.concatenate(bodies)
        pick = rng.choice(len(poses), size=min(frames_per_set, len(poses)), replace=False)
        corpus_pool = np.concatenate([body_frame(c) for c in corpus_clips])
        corpus_pool = corpus_pool[rng.choice(len(corpus_pool), size=min(5 * frames_per_set, len(corpus_pool)),
                                             replace=False)]
        to_corpus = _nearest_distances(poses[pick], corpus_pool)
        to_reference = np.array([_nearest_distances(poses[i:i + 1], poses[owner != owner[i]])[0] for i in pick[:400]])
        label, unit = _LABEL_OF["nearest_frame_ratio"]
        rows.append(RealismRow("nearest_frame_ratio" + suffix, label + note, unit, 1.0,
                               float(to_corpus.mean() / max(to_reference.mean(), 1e-9)), max_ratio=2.0))
        rows.append(RealismRow("nearest_real_to_corpus_cm" + suffix, "nearest-frame distance reference->corpus" + note,
                               "cm", float(100 * to_reference.mean()), float(100 * to_corpus.mean())))
    return rows


def standing_pose_by_joint(reference: Sequence[np.ndarray], corpus: Sequence[np.ndarray]) -> str:
    """A Markdown table of where the two mean standing poses differ, joint by joint (body frame).

    ``reference`` is retargeted onto the corpus's skeleton first, as for the headline row, so
    the table shows posture, not proportions: the joints worth changing in a corpus generator.
    """
    real = _mean_standing_pose([uniform_skeleton(c) for c in reference])
    ours = _mean_standing_pose(corpus)

    def xyz(point: np.ndarray) -> str:
        return ", ".join(f"{v:+.3f}" for v in point)

    lines = ["| joint | reference (x, y, z) m | corpus (x, y, z) m | distance cm |", "|---|---|---|---|"]
    for index in np.argsort(-np.linalg.norm(real - ours, axis=-1)):
        lines.append(f"| {sk.JOINT_NAMES[index]} | {xyz(real[index])} | {xyz(ours[index])} | "
                     f"{100 * np.linalg.norm(real[index] - ours[index]):.1f} |")
    return "\n".join(lines)


def format_report(rows: Sequence[RealismRow]) -> str:
    """A Markdown table: statistic, reference, corpus, ratio, within target."""
    lines = ["| statistic | unit | reference | corpus | corpus / reference | close |", "|---|---|---|---|---|---|"]
    for row in rows:
        spread = (f" (p10-p90 {row.reference_p10:.3g}-{row.reference_p90:.3g})"
                  if row.reference_p10 is not None and row.reference_p90 is not None else "")
        lines.append(f"| {row.label} | {row.unit} | {row.reference:.3g}{spread} | {row.corpus:.3g} | "
                     f"{row.ratio:.2f} | {'yes' if row.close else 'no'} |")
    headline = [r for r in rows if r.key in {k for k, *_ in HEADLINE}]
    lines.append("")
    lines.append(f"{sum(r.close for r in headline)} of {len(headline)} headline statistics are within 25% of the "
                 "reference (or inside its clips' p10-p90 range).")
    return "\n".join(lines)


# Loading the two sides ---------------------------------------------------------------------------

# Reference contents (Bandai-style ``index.json`` labels) per group.
_REFERENCE_GROUPS = {"walk": ("walk",), "wave": ("wave-left-hand", "wave-right-hand", "wave-both-hands"),
                     "raise": ("raise-up-left-hand", "raise-up-right-hand", "raise-up-both-hands")}
# Frames at the start of an arm-action clip, before the arm moves, taken as the standing pose.
STANDING_LEAD_FRAMES = 8
# ... but only while the body is still: the Bandai clips start their action at once (over their
# first 8 frames the wrists already move at 0.3-3 m/s and, in the "active" style, rise 34 cm above
# the pelvis on average), so 8 fixed frames measured the start of the wave, not a standing pose.
# A frame counts while no joint moves faster than this on the way to the next one.
STILL_JOINT_SPEED = 0.3  # m/s


def still_lead(joints: np.ndarray, max_frames: int = STANDING_LEAD_FRAMES,
               max_speed: float = STILL_JOINT_SPEED) -> np.ndarray:
    """The first frames (at least one, at most ``max_frames``) before any joint moves at ``max_speed`` or more."""
    fastest = np.linalg.norm(np.diff(joints[:max_frames], axis=0), axis=-1).max(axis=-1) * FPS
    moving = np.flatnonzero(fastest >= max_speed)
    return joints[:1 + (int(moving[0]) if len(moving) else len(fastest))]


def group_reference(clips: Mapping[str, np.ndarray], contents: Mapping[str, str]) -> dict[str, list[np.ndarray]]:
    """Reference clips grouped by content label; standing poses from the first frames of arm actions."""
    groups: dict[str, list[np.ndarray]] = {g: [] for g in GROUPS}
    for name, joints in clips.items():
        content = contents.get(name, "")
        for group, names in _REFERENCE_GROUPS.items():
            if content in names:
                groups[group].append(joints)
                if group in ("wave", "raise"):
                    groups["stand"].append(still_lead(joints))
    return groups


def group_corpus(samples: Sequence[SequentialSample]) -> dict[str, list[np.ndarray]]:
    """Segments of a labelled corpus grouped: plain forward walks, waves, raises, standing idles."""
    groups: dict[str, list[np.ndarray]] = {g: [] for g in GROUPS}
    for sample in samples:
        joints = features_to_joints(sample.concatenated_features())
        start = 0
        for segment in sample.segments:
            label = SegmentLabel.from_json(segment.label) if segment.label else None
            part = joints[start:start + segment.length]
            start += segment.length
            if label is None or label.prelude is not None or label.state_before is not BodyState.STANDING:
                continue
            if label.family == "walk" and label.direction is Direction.FORWARD and label.reference is None:
                groups["walk"].append(part)
            elif label.family == "wave":
                groups["wave"].append(part)
            elif label.family == "raise_arms":
                groups["raise"].append(part)
            elif label.family == "idle":
                groups["stand"].append(still_lead(part))
    return groups


def autoencoder_rows(reference_clips: Sequence[np.ndarray], corpus_clips: Sequence[np.ndarray],
                     encode_decode: Callable[[np.ndarray], np.ndarray]) -> list[RealismRow]:
    """Reconstruction error of a motion autoencoder on real clips against corpus clips.

    ``encode_decode`` maps features (T, 263) to their reconstruction (same shape, de-normalised);
    errors are the mean absolute joint position error (mm) of the recovered joints.
    """
    def error(clips: Sequence[np.ndarray]) -> float:
        values = []
        for joints in clips:
            features = joints_to_features(np.asarray(joints, dtype=np.float64))
            usable = len(features) // 4 * 4
            if usable < 8:
                continue
            original = features_to_joints(features[:usable])
            rebuilt = features_to_joints(np.asarray(encode_decode(features[:usable]), dtype=np.float64))
            values.append(np.linalg.norm(body_frame(rebuilt) - body_frame(original), axis=-1).mean())
        return 1000.0 * float(np.mean(values)) if values else float("nan")

    corpus_error, reference_error = error(corpus_clips), error(reference_clips)
    return [RealismRow("autoencoder_mm", "autoencoder joint error, real clips (reference col.: corpus clips)", "mm",
                       corpus_error, reference_error, max_ratio=2.0)]
