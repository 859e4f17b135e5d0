"""CLI sub-commands, one module each (discovered by `certroa.cli`)."""
