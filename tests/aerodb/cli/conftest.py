"""Fixtures of the command-line tests, from the tests of the layers the commands drive.

The commands' tests live here (tests/aerodb/cli/ mirrors aerodb/cli/); the data
they run on is made by the same fixtures as the library's own tests.
"""

from tests.aerodb.db.conftest import (  # noqa: F401  (fixtures, used by name)
    _pg_schemas,
    db,
    db_url,
    new_db_url,
    pg_schema_url,
    provenance,
    record,
)
from tests.aerodb.identify.conftest import paper_flow, paper_ref, signal  # noqa: F401
from tests.aerodb.stereo.conftest import secchi_rec  # noqa: F401
