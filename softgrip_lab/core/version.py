"""The package version, in the one place that every layer may import it from."""

__version__ = "0.1.0"
