"""seqmotion: sequential texts to one continuous human motion (Li et al., ICCV 2023)."""

__version__ = "0.1.0"
