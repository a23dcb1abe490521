"""Built-in shape parameters (constraints)."""
