"""zenzero: MuZero-family training as separate processes over Eclipse Zenoh."""

__version__ = "0.1.0"
