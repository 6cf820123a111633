"""Where each quantity sits in the 263-d HumanML3D feature vector.

| slice        | size | content                                                     |
|--------------|------|-------------------------------------------------------------|
| ROOT_YAW_VEL | 1    | root yaw velocity, half-angle (rad/frame)                   |
| ROOT_LIN_VEL | 2    | root (x, z) velocity in the heading frame of frame t+1      |
| ROOT_HEIGHT  | 1    | root height y                                               |
| RIC          | 63   | joints 1..21 relative to the root, in the heading frame     |
| ROT6D        | 126  | 6-D local rotations of joints 1..21                         |
| LOCAL_VEL    | 66   | velocities of joints 0..21 in the heading frame of frame t  |
| CONTACTS     | 4    | foot contacts: left ankle, left toe, right ankle, right toe |
"""

from __future__ import annotations

NUM_FEATURES = 263
ROOT_YAW_VEL = slice(0, 1)
ROOT_LIN_VEL = slice(1, 3)
ROOT_HEIGHT = slice(3, 4)
ROOT = slice(0, 4)
RIC = slice(4, 67)
ROT6D = slice(67, 193)
LOCAL_VEL = slice(193, 259)
CONTACTS = slice(259, 263)
# The root's own velocity: its yaw and (x, z) velocity, and joint 0's (x, y, z) in LOCAL_VEL.
ROOT_VELOCITY_CHANNELS: tuple[int, ...] = (*range(ROOT_YAW_VEL.start, ROOT_LIN_VEL.stop),
                                           *range(LOCAL_VEL.start, LOCAL_VEL.start + 3))
# The motion autoencoder sees every dimension but the contacts.
NON_CONTACT = slice(0, 259)

# Groups whose std HumanML3D replaces by the group's mean std (cal_mean_variance).
STD_GROUPS: tuple[slice, ...] = (ROOT_YAW_VEL, ROOT_LIN_VEL, ROOT_HEIGHT, RIC, ROT6D, LOCAL_VEL, CONTACTS)
