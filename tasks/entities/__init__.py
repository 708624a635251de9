"""Composer entities: arenas, props and robots."""
