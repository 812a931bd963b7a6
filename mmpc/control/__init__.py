"""Control laws, one per module."""
