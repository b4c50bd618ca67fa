"""Orchestration of the node graph, the hardware trial runner, experiment commands."""
