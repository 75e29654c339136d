"""The shared description of the CBM-style CoDi machine.

What the golden model (``emulator``), the gateware (``hdl``) and every host device take:

- ``errors``: the user-facing error classes;
- ``checks``, ``files``: the one integer/number checker and the one JSON reader and atomic
  writer every layer uses;
- ``presets``, ``geometry``, ``config``: the rule parameters, the box, the machine
  configuration (box, preset, input cells, output channels, limits);
- ``design``: a configuration with its lane count (``Design``), validated once;
- ``chromosome``, ``phenotype``: the genotype and the cell state, and their memory words;
- ``timing``: the machine's cycle counts for a ``Design``.
"""

from .errors import CbmError, ConfigError, ChromosomeError, FileFormatError, InputError
from .presets import Preset, PRESETS, get_preset, preset_names
from .geometry import Box, parse_size
from .config import MachineConfig, check_drives, face_centre_io, machine_config
from .design import Design, default_lanes
from .chromosome import Chromosome, random_chromosomes, validate_segments
from .phenotype import Phenotype
from .timing import Timing

__all__ = ["CbmError", "ConfigError", "ChromosomeError", "FileFormatError", "InputError",
           "Preset", "PRESETS", "get_preset", "preset_names", "Box", "parse_size",
           "MachineConfig", "check_drives", "face_centre_io", "machine_config", "Design",
           "default_lanes", "Chromosome", "random_chromosomes", "validate_segments", "Phenotype",
           "Timing"]
