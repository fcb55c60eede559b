"""coopsteer: haptic shared control of steering based on cooperative status."""

__version__ = "0.1.0"
