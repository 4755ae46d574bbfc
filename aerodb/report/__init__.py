"""Figures and the HTML/Markdown case comparison report."""

__all__: list[str] = []
