"""One module per ``cbm`` subcommand (see ``host.cli``)."""
