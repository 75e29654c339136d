"""Golden model of the CBM-style CoDi machine.

- ``presets``, ``geometry``, ``config``: the rule parameters, the box, the machine
  configuration;
- ``chromosome``: the genotype (segments, random generation, files);
- ``phenotype``: cell state and its packed memory word;
- ``local_rule``: the cell rule written straight from the spec (the reference);
- ``growth``, ``signaling``: the fast batched model of the two phases;
- ``model``: ``Emulator``, the two phases together;
- ``vectors``: golden stimulus/response files for the gateware and other simulators;
- ``timing``: the machine's cycle counts.
"""

from .errors import CbmError, ConfigError, ChromosomeError, FileFormatError, InputError
from .presets import Preset, PRESETS, get_preset
from .geometry import Box, parse_size
from .config import MachineConfig
from .chromosome import Chromosome, random_chromosomes, validate_segments
from .phenotype import Phenotype
from .growth import grow, GrowthResult
from .signaling import SignalState

__all__ = ["CbmError", "ConfigError", "ChromosomeError", "FileFormatError", "InputError",
           "Preset", "PRESETS", "get_preset", "Box", "parse_size", "MachineConfig",
           "Chromosome", "random_chromosomes", "validate_segments", "Phenotype", "grow",
           "GrowthResult", "SignalState"]
