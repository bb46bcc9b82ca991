"""Every SQL statement of the service, in modules by table group.

``releases``: release rows and quotas; ``attempts``: attempts, samples and failures; ``slots``,
``signatures`` and ``scheduling``: the scheduler's claims and dispatch; ``release_store``: the
library's ``ReleaseStore`` over PostgreSQL; ``packaging``: the packager's hand-off; ``views``: the
API's read-only queries. The names below are the ones used as ``store.<name>``; import the rest
from their module.
"""

from services.common.store.attempts import attempt_rows, candidate_of, lock_attempt, sample_rows
from services.common.store.releases import (
    cancel_release,
    create_release,
    get_release,
    release_dir,
    spec_of,
    start_release,
    targets_of,
)

__all__ = ["attempt_rows", "cancel_release", "candidate_of", "create_release", "get_release", "lock_attempt",
           "release_dir", "sample_rows", "spec_of", "start_release", "targets_of"]
