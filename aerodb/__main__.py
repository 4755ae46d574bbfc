"""``python -m aerodb`` runs the ``aerodb`` command line."""

from aerodb.cli import main

main()
