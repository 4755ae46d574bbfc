"""Fixtures of the command-line tests: the stereo ones come from the stereo tests' conftest."""

from tests.aerodb.stereo.conftest import secchi_rec  # noqa: F401  (a fixture, used by name)
