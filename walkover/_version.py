"""The package version, in a leaf module so that every layer can name it without importing the package API."""

__version__ = "0.2.0"
