"""Benchmarks and synthetic test rasters for parkcosim (not part of the installed packages)."""
