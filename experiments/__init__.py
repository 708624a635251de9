"""Experiment entry points: training, evaluation, plots, rendering and benchmarks."""
