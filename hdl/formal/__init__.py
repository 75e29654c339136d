"""What the formal proofs compare: the gateware beside references independent of it.

- ``spec_cell``: the cell rule transcribed from ``shared/spec/codi-model.md`` (combinational);
- ``miters``: the pipelined cell rule against it, and the sweep window against the box's
  geometry, each with one ``ok`` output.

``host.toolchain.prove`` (``cbm prove``) proves them with Yosys's SAT solver.
"""
