"""The `walkover` command line: one small module per command group, one parser."""
