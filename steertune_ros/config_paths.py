"""Locate the package's config/ files in an installed ament prefix or in the source checkout."""

from __future__ import annotations

from pathlib import Path

__all__ = ["PACKAGE_NAME", "config_candidates", "config_file"]

PACKAGE_NAME = "steertune_ros"


def config_candidates(name: str) -> list:
    """Return where ``config/<name>`` may live: the installed share directory, then the source."""
    candidates = []
    try:
        from ament_index_python.packages import get_package_share_directory
    except ImportError:
        get_package_share_directory = None
    if get_package_share_directory is not None:
        try:
            candidates.append(Path(get_package_share_directory(PACKAGE_NAME)) / "config" / name)
        except (LookupError, ValueError, OSError):
            pass  # not installed in an ament prefix: use the source tree
    candidates.append(Path(__file__).resolve().parents[1] / "config" / name)
    return candidates


def config_file(name: str):
    """Return the first existing ``config/<name>``, or None."""
    for path in config_candidates(name):
        if path.is_file():
            return path
    return None
