"""Composition: one run (simulate -> write -> summarize -> plot) and studies over many
runs (sweeps of the camera gains)."""
