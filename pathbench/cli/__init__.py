"""The command line (thin: parse, call the library, render)."""
