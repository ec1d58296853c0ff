"""teachbot: teach a robot arm object-manipulation tasks by talking to it and showing it once."""

__version__ = "0.1.0"
