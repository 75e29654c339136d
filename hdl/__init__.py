"""Gateware of the CBM-style CoDi machine (Amaranth HDL), and the wire format it owns.

- ``cell``: the CoDi cell rule (one pipelined component, both phases, any preset);
- ``window``: delay lines and boundary multiplexers that give a cell its neighbours;
- ``sweep``: the raster-order sweep pipeline (``L`` lanes, in-place write-back);
- ``io``: input drives and output-channel sums;
- ``controller``: the command state machine behind the host streams;
- ``machine``: the top level, ``Machine(design)`` for a ``machine.Design``;
- ``modules``: several machines behind one command stream (``ModuleArray``), in order;
- ``verilog``: Verilog generation (the bare machine, and the serial top);
- ``uart``, ``link``, ``serial_top``: the machine on a serial line (8N1 UART, CRC-checked
  frames; the wire formats are ``machine.protocol`` and ``machine.serial_format``);
- ``board_top``: a board's top level (PLL, reset synchroniser, the serial machine);
- ``formal``: what the proofs compare (the spec's cell rule transcribed, the miters);
  ``host.toolchain.prove`` runs them.

This package imports Amaranth, itself and the shared description ``machine`` only (a test
checks it); the host side of the protocol, the simulation driver and the tool runners live
in ``host``.  ``docs/machine.md`` describes the design; ``machine.timing`` its cycle counts.
"""
