"""The package version, in a module of its own so that every layer can name its writer."""

__version__ = "0.1.0"

GENERATOR = f"ifrecon {__version__}"
"""What ifrecon records as the writer of every file and folder it writes."""
