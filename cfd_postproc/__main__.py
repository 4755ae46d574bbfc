"""``python -m cfd_postproc`` runs the ``cfd-postproc`` command line."""

from .cli import main

main()
