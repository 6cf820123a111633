"""Datasets on disk: typed samples, and loaders/writers for the HumanML3D and sequential layouts.

* :mod:`~seqmotion.data.types`: :class:`Caption`, :class:`Segment`, :class:`SequentialSample`,
  :class:`MotionClip` (immutable, read-only float32 features).
* :mod:`~seqmotion.data.captions`: the ``caption#tokens[#start#end]`` line formats.
* :mod:`~seqmotion.data.humanml3d`: HumanML3D's ``new_joint_vecs``/``texts`` layout and Mean/Std.
* :mod:`~seqmotion.data.sequential`: the paper's ``<name>_C000.npy`` + ``<name>.txt`` layout.
* :mod:`~seqmotion.data.splits`: split files.
* :mod:`~seqmotion.data.folders`: one split of a training folder of either layout, the pair crop
  and the normaliser (what training and evaluation read).
* :mod:`~seqmotion.data.labels`: the built-in corpus's structured segment labels.
* :mod:`~seqmotion.data.bvh_import` / :mod:`~seqmotion.data.mocap_import`: real motion capture in.
"""

from seqmotion.data.captions import (
    format_caption_line,
    parse_caption_line,
    read_caption_file,
    write_caption_file,
)
from seqmotion.data.humanml3d import (
    KNOWN_NAN_CLIPS,
    load_humanml3d,
    load_mean_std,
    read_feature_file,
    subclip_name,
    write_humanml3d_clip,
    write_mean_std,
)
from seqmotion.data.sequential import (
    SequentialLayout,
    detect_layout,
    is_sample_complete,
    load_sequential,
    load_sequential_sample,
    segment_file_name,
    write_sequential_sample,
)
from seqmotion.data.splits import find_split_file, read_split, write_split
from seqmotion.data.types import (
    FEATURE_DIM,
    Caption,
    MotionClip,
    Segment,
    SequentialSample,
    check_name,
    freeze_features,
    sorted_by_length,
)

__all__ = [
    "FEATURE_DIM",
    "KNOWN_NAN_CLIPS",
    "Caption",
    "MotionClip",
    "Segment",
    "SequentialLayout",
    "SequentialSample",
    "check_name",
    "detect_layout",
    "find_split_file",
    "format_caption_line",
    "freeze_features",
    "is_sample_complete",
    "load_humanml3d",
    "load_mean_std",
    "load_sequential",
    "load_sequential_sample",
    "parse_caption_line",
    "read_caption_file",
    "read_feature_file",
    "read_split",
    "segment_file_name",
    "sorted_by_length",
    "subclip_name",
    "write_caption_file",
    "write_humanml3d_clip",
    "write_mean_std",
    "write_sequential_sample",
    "write_split",
]
