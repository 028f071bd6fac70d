"""The version of sphcore (a leaf: the run files' provenance reads it without importing the package's API)."""
__version__ = "0.1.0"
