"""The released ST2M and T2M generators: reading their run folders into seqmotion model folders."""

from seqmotion.official.convert import (
    ConversionResult,
    OfficialSource,
    convert_checkpoint,
    official_switches,
    read_opt_file,
)

__all__ = ["ConversionResult", "OfficialSource", "convert_checkpoint", "official_switches", "read_opt_file"]
