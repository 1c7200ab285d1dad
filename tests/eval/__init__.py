"""Tests of vision_transport.eval (run directories, metrics, plots)."""
