"""The ``cbm`` command: ``cli`` dispatches to one module per subcommand; ``options`` holds the machine options shared by ``cbm verilog``, ``simulate`` and ``synth``."""
