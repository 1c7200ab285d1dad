"""Evaluation: metrics, plots and run directories."""
