"""Gateware of the CBM-style CoDi machine (Amaranth HDL), and the wire format it owns.

- ``cell``: the CoDi cell rule (one pipelined component, both phases, any preset);
- ``window``: delay lines and boundary multiplexers that give a cell its neighbours;
- ``sweep``: the raster-order sweep pipeline (``L`` lanes, in-place write-back);
- ``io``: input drives and output-channel sums;
- ``controller``: the command state machine behind the host streams;
- ``machine``: the top level, ``Machine(design)`` for a ``machine.Design``;
- ``modules``: several machines behind one command stream (``ModuleArray``), in order;
- ``protocol``: the wire format (opcodes, word layouts, INFO words; no gateware);
- ``verilog``: Verilog generation (the bare machine, and the serial top);
- ``uart``, ``link``, ``serial_top``, ``serial_format``: the machine on a serial line (8N1
  UART, CRC-checked frames; ``serial_format`` is the link's wire format, no gateware);
- ``board_top``: a board's top level (PLL, reset synchroniser, the serial machine).

This package imports Amaranth, itself and the shared description ``machine`` only (a test
checks it); the host side of the protocol, the simulation driver and the tool runners live
in ``host``.  ``docs/machine.md`` describes the design; ``machine.timing`` its cycle counts.
"""
