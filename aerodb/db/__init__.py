"""The versioned aerodynamic coefficient database."""

__all__: list[str] = []
