"""Library functions behind the CLI commands (one per command); no typer here."""
