"""Backends read the compiled IR and write other tools' formats (DOT, JSON, PRISM, DRN)."""
