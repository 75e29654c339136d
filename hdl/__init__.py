"""Gateware of the CBM-style CoDi machine (Amaranth HDL).

- ``cell``: the CoDi cell rule (one combinational component, both phases, any preset);
- ``window``: delay lines and boundary multiplexers that give a cell its neighbours;
- ``sweep``: the raster-order sweep pipeline (``L`` lanes, in-place write-back);
- ``io``: input drives and output-channel sums;
- ``controller``: the command state machine behind the host streams;
- ``machine``: the top level, ``Machine(config, lanes)``;
- ``protocol``: the host protocol (command encoding, response decoding; no gateware);
- ``sim``: driving a ``Machine`` in Amaranth's simulator;
- ``verilog``: Verilog generation.

``docs/machine.md`` describes the design; ``emulator.timing`` its cycle counts.
"""
