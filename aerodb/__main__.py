"""``python -m aerodb`` runs the ``aerodb`` command line."""

from .cli import main

main()
