"""Excitation: road-frequency sweeps, ISO 8608 random roads, bumps, desired seat motion."""
