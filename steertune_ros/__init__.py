"""Standstill auto-tuning of error-based ADRC for electro-hydraulic articulated steering."""

__version__ = "0.1.0"
