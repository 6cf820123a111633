"""Shared fixtures: the real HumanML3D golden sample and small synthetic motions."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
import torch
from hypothesis import settings

from seqmotion import skeleton as sk
from seqmotion.representation import forward_kinematics
from seqmotion.rotations import qfrom_axis_angle, qmul, quat_to_matrix

# Small tensors: one thread avoids thread hand-offs that dominate on a busy 2-core machine.
torch.set_num_threads(1)

# The same property-test examples on every run, so CI cannot fail on a draw no one has seen;
# HYPOTHESIS_PROFILE=explore draws new ones when hunting for bugs locally.
settings.register_profile("ci", derandomize=True)
settings.register_profile("explore", derandomize=False)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))

# The shared reference folder sits beside the checkout (../shared); CI lays it out the same way.
_DEFAULT_REFERENCE = Path(__file__).resolve().parents[2] / "shared" / "reference"
REFERENCE_DIR = Path(os.environ.get("SEQMOTION_REFERENCE_DIR", _DEFAULT_REFERENCE))
GOLDEN_DIR = REFERENCE_DIR / "humanml3d"


@pytest.fixture(scope="session")
def golden_features() -> np.ndarray:
    return np.load(GOLDEN_DIR / "012314_new_joint_vecs.npy")


@pytest.fixture(scope="session")
def golden_joints() -> np.ndarray:
    return np.load(GOLDEN_DIR / "012314_new_joints.npy")


@pytest.fixture(scope="session")
def golden_mean_std() -> tuple[np.ndarray, np.ndarray]:
    return np.load(GOLDEN_DIR / "Mean.npy"), np.load(GOLDEN_DIR / "Std.npy")


def synthetic_motion(seed: int, frames: int = 80) -> np.ndarray:
    """A rigid-skeleton motion (T, 22, 3): smooth random joint rotations, a walk and a turn."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 1.0, frames)[:, None]
    axes = rng.normal(size=(sk.NUM_JOINTS, 3))
    amplitude = rng.uniform(0.1, 0.7, size=sk.NUM_JOINTS)
    phase = rng.uniform(0, 2 * np.pi, size=sk.NUM_JOINTS)
    freq = rng.uniform(0.5, 2.0, size=sk.NUM_JOINTS)
    angles = amplitude * np.sin(2 * np.pi * freq * t + phase)  # (T, 22)
    local = qfrom_axis_angle(np.broadcast_to(axes, (frames, sk.NUM_JOINTS, 3)), angles)
    yaw = rng.uniform(-np.pi, np.pi) + rng.uniform(-1.5, 1.5) * t[:, 0]
    heading = qfrom_axis_angle(np.array([0.0, 1.0, 0.0]), yaw)
    local[:, 0] = qmul(heading, local[:, 0])
    root = np.stack((1.2 * t[:, 0], 0.95 + 0.03 * np.sin(6 * t[:, 0]), 0.4 * t[:, 0] ** 2), axis=-1)
    mats = quat_to_matrix(local)
    return forward_kinematics(mats[:, 0], mats, root)


@pytest.fixture(scope="session")
def corpus(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The built-in corpus at its ``tiny`` preset (sequential root with a humanml3d/ copy)."""
    from seqmotion.synth.corpus import synthesize

    root = tmp_path_factory.mktemp("corpus") / "tiny"
    synthesize(root, preset="tiny", seed=0, progress=False)
    return root
