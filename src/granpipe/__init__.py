"""granpipe: discrete-element simulations of granular chains in vibrated tubes."""

__version__ = "0.1.0"
