"""The HumanML3D 263-d motion representation: extraction, recovery, normalisation."""

from seqmotion.representation.features import joints_to_features, uniform_skeleton
from seqmotion.representation.normalization import Normalizer, compute_mean_std, feature_weighted_std
from seqmotion.representation.recover import (
    RecoveryMethod,
    features_to_joints,
    features_to_joints_torch,
    forward_kinematics,
    recover_root,
)

__all__ = [
    "Normalizer",
    "RecoveryMethod",
    "compute_mean_std",
    "feature_weighted_std",
    "features_to_joints",
    "features_to_joints_torch",
    "forward_kinematics",
    "joints_to_features",
    "recover_root",
    "uniform_skeleton",
]
