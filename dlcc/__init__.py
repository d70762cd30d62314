"""Dynamic load carrying capacity of flexible-link arms on a moving base under feedback linearization."""

__version__ = "0.1.0"
