"""CLI sub-commands, one module each (listed in `certroa.cli.COMMANDS`)."""
