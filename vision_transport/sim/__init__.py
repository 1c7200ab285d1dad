"""Simulation: the only subpackage that imports pybullet."""
