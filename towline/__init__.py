"""Towline: cable and towed-body behaviour behind a turning vehicle."""

__version__ = "0.1.0"
