"""seat_env: a Gymnasium benchmark for robust and learned control of a heavy-truck driver's seat."""

__version__ = "0.1.0"
