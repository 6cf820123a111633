"""HumanML3D features -> joint positions, in numpy and in torch.

Two recovery paths:

* ``"ric"``: integrate the root's yaw and linear velocities, then place joints 1..21 from
  their root-relative positions (how HumanML3D makes ``new_joints``);
* ``"rot"``: the same root, then forward kinematics of the 6-D local rotations on the target
  skeleton (bone lengths exact by construction).

The torch versions work on any leading batch shape, are differentiable, and are meant for
training losses and metrics; the numpy versions for files and tests.
"""

from __future__ import annotations

import itertools
from typing import Literal

import numpy as np
import torch

from seqmotion import skeleton as sk
from seqmotion.errors import InputError
from seqmotion.fileio import check_features
from seqmotion.representation import layout
from seqmotion.rotations import cont6d_to_matrix, qinv, qrot, quat_to_matrix

RecoveryMethod = Literal["ric", "rot"]


# ----------------------------------------------------------------------------- numpy


def recover_root(features: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Root heading quaternions (..., T, 4) and root positions (..., T, 3) from features.

    The yaw at frame t sums the velocities of frames < t; the stored value is half the yaw
    angle, so the quaternion [cos a, 0, sin a, 0] turns by 2a about +Y.
    """
    yaw_vel = features[..., 0]
    half_angle = np.zeros_like(yaw_vel)
    half_angle[..., 1:] = np.cumsum(yaw_vel[..., :-1], axis=-1)
    heading = np.zeros((*yaw_vel.shape, 4))
    heading[..., 0] = np.cos(half_angle)
    heading[..., 2] = np.sin(half_angle)

    step = np.zeros((*yaw_vel.shape, 3))
    step[..., 1:, 0] = features[..., :-1, 1]
    step[..., 1:, 2] = features[..., :-1, 2]
    position = np.cumsum(qrot(qinv(heading), step), axis=-2)
    position[..., 1] = features[..., 3]
    return heading, position


def _recover_ric(features: np.ndarray) -> np.ndarray:
    heading, root = recover_root(features)
    local = features[..., layout.RIC].reshape(*features.shape[:-1], sk.NUM_JOINTS - 1, 3)
    joints = qrot(qinv(heading)[..., None, :], local)
    joints = joints + (root * np.array([1.0, 0.0, 1.0]))[..., None, :]
    return np.concatenate((root[..., None, :], joints), axis=-2)


def forward_kinematics(root_rotation: np.ndarray, local_rotations: np.ndarray, root_position: np.ndarray) -> np.ndarray:
    """FK on the target skeleton with rotation matrices.

    ``root_rotation`` (..., 3, 3), ``local_rotations`` (..., 22, 3, 3) (entry 0 ignored),
    ``root_position`` (..., 3) -> joints (..., 22, 3). Every chain starts from the root
    rotation, the arm chains included (they start at spine3; see ``features.py``).
    """
    joints = np.zeros((*root_position.shape[:-1], sk.NUM_JOINTS, 3))
    joints[..., 0, :] = root_position
    for chain in sk.KINEMATIC_CHAINS:
        accumulated = root_rotation
        for parent, child in itertools.pairwise(chain):
            accumulated = accumulated @ local_rotations[..., child, :, :]
            joints[..., child, :] = joints[..., parent, :] + accumulated @ sk.TARGET_OFFSETS[child]
    return joints


def _recover_rot(features: np.ndarray) -> np.ndarray:
    heading, root = recover_root(features)
    d6 = features[..., layout.ROT6D].reshape(*features.shape[:-1], sk.NUM_JOINTS - 1, 6)
    local = np.concatenate((np.broadcast_to(np.eye(3), (*d6.shape[:-2], 1, 3, 3)), cont6d_to_matrix(d6)), axis=-3)
    return forward_kinematics(quat_to_matrix(heading), local, root)


def features_to_joints(features: np.ndarray, method: RecoveryMethod = "ric") -> np.ndarray:
    """Features (T, 263) -> joint positions (T, 22, 3), float64."""
    feats = check_features(features)
    if method == "ric":
        return _recover_ric(feats)
    if method == "rot":
        return _recover_rot(feats)
    raise InputError(f"unknown recovery method {method!r}; use 'ric' or 'rot'")


# ----------------------------------------------------------------------------- torch


def _qrot_t(q: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    u = q[..., 1:]
    uv = torch.cross(u.expand_as(v), v, dim=-1)
    uuv = torch.cross(u.expand_as(v), uv, dim=-1)
    return v + 2.0 * (q[..., :1] * uv + uuv)


def _yaw_inverse_t(features: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Inverse heading quaternions (..., T, 4) and root positions (..., T, 3)."""
    yaw_vel = features[..., 0]
    half_angle = torch.cat((torch.zeros_like(yaw_vel[..., :1]), torch.cumsum(yaw_vel[..., :-1], dim=-1)), dim=-1)
    zeros = torch.zeros_like(half_angle)
    inverse_heading = torch.stack((torch.cos(half_angle), zeros, -torch.sin(half_angle), zeros), dim=-1)
    step = torch.stack((features[..., :-1, 1], torch.zeros_like(features[..., :-1, 1]), features[..., :-1, 2]), dim=-1)
    step = torch.cat((torch.zeros_like(step[..., :1, :]), step), dim=-2)
    position = torch.cumsum(_qrot_t(inverse_heading, step), dim=-2)
    position = torch.stack((position[..., 0], features[..., 3], position[..., 2]), dim=-1)
    return inverse_heading, position


def _cont6d_to_matrix_t(d6: torch.Tensor) -> torch.Tensor:
    a = torch.nn.functional.normalize(d6[..., 0:3], dim=-1)
    b3 = torch.nn.functional.normalize(torch.cross(a, d6[..., 3:6], dim=-1), dim=-1)
    b2 = torch.cross(b3, a, dim=-1)
    return torch.stack((a, b2, b3), dim=-1)


def features_to_joints_torch(features: torch.Tensor, method: RecoveryMethod = "ric") -> torch.Tensor:
    """Batched, differentiable recovery: features (..., T, 263) -> joints (..., T, 22, 3)."""
    if features.shape[-1] != layout.NUM_FEATURES or features.dim() < 2:
        raise InputError(f"features must have shape (..., T, 263), got {tuple(features.shape)}")
    inverse_heading, root = _yaw_inverse_t(features)
    if method == "ric":
        local = features[..., layout.RIC].reshape(*features.shape[:-1], sk.NUM_JOINTS - 1, 3)
        joints = _qrot_t(inverse_heading[..., None, :], local)
        joints = joints + torch.stack((root[..., 0], torch.zeros_like(root[..., 0]), root[..., 2]), -1)[..., None, :]
        return torch.cat((root[..., None, :], joints), dim=-2)
    if method != "rot":
        raise InputError(f"unknown recovery method {method!r}; use 'ric' or 'rot'")
    d6 = features[..., layout.ROT6D].reshape(*features.shape[:-1], sk.NUM_JOINTS - 1, 6)
    local = _cont6d_to_matrix_t(d6)
    # Root rotation matrix about +Y from the (inverse) heading: angle 2a, R = Ry(2a).
    w, y = inverse_heading[..., 0], -inverse_heading[..., 2]
    cos2, sin2 = w * w - y * y, 2 * w * y
    one, zero = torch.ones_like(cos2), torch.zeros_like(cos2)
    root_rot = torch.stack((cos2, zero, sin2, zero, one, zero, -sin2, zero, cos2), dim=-1).reshape(*cos2.shape, 3, 3)
    offsets = torch.tensor(np.array(sk.TARGET_OFFSETS), dtype=features.dtype, device=features.device)
    positions: list[torch.Tensor | None] = [None] * sk.NUM_JOINTS
    positions[0] = root
    for chain in sk.KINEMATIC_CHAINS:
        accumulated = root_rot
        for parent, child in itertools.pairwise(chain):
            accumulated = accumulated @ local[..., child - 1, :, :]
            positions[child] = positions[parent] + (accumulated @ offsets[child, :, None])[..., 0]
    return torch.stack(positions, dim=-2)  # type: ignore[arg-type]
