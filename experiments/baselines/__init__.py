"""Comparison runs with other codebases (optional; not dependencies of cvae-her)."""
