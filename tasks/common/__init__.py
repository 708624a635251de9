"""Shared pieces of the tasks: assets, registry, goal functions and per-step kernels."""
