"""Export of joint-position motions: BVH (with full-orientation IK) and web-viewer JSON."""

from seqmotion.export.bvh import (
    END_SITES,
    FILE_JOINT_ORDER,
    ROTATION_ORDER,
    BvhMotion,
    check_fps,
    continuous_euler,
    format_bvh,
    joints_to_bvh_motion,
    save_bvh,
    write_bvh,
)
from seqmotion.export.ik import (
    fit_rest_offsets,
    forward_kinematics,
    global_rotations,
    inverse_kinematics,
    project_to_skeleton,
    tpose_offsets,
)
from seqmotion.export.web_json import save_web_json, web_json_document

__all__ = [
    "END_SITES",
    "FILE_JOINT_ORDER",
    "ROTATION_ORDER",
    "BvhMotion",
    "check_fps",
    "continuous_euler",
    "fit_rest_offsets",
    "format_bvh",
    "forward_kinematics",
    "global_rotations",
    "inverse_kinematics",
    "joints_to_bvh_motion",
    "project_to_skeleton",
    "save_bvh",
    "save_web_json",
    "tpose_offsets",
    "web_json_document",
    "write_bvh",
]
