"""shapeparam.cli."""
