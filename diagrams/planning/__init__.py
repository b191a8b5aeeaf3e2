"""Paths and references: the quintic tip path, joint paths, precomputed references, resolved-rate schemes, orbit-angle planning, move durations and tasks (paper: eqs. 14-16)."""
