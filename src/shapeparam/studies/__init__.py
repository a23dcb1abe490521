"""Reproducible studies of the paper's examples: pure computation, no output."""
