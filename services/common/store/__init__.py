"""Every SQL statement of the service, in modules by table group.

``releases``: release rows and quotas; ``attempts``: attempts, samples, failures and signatures.
"""

from services.common.store.attempts import (
                                            attempt_rows,
                                            candidate_of,
                                            in_doubt,
                                            lock_attempt,
                                            record_accepted,
                                            record_failure,
                                            record_lost_delivery,
                                            running_attempts,
                                            sample_rows,
                                            slots_in_doubt,
)
from services.common.store.releases import (
                                            ReleaseNotFound,
                                            cancel_release,
                                            create_release,
                                            get_release,
                                            hand_off_if_quotas_met,
                                            release_dir,
                                            spec_of,
                                            start_release,
                                            targets_of,
)

__all__ = ["ReleaseNotFound", "attempt_rows", "cancel_release", "candidate_of", "create_release", "get_release",
           "hand_off_if_quotas_met", "in_doubt", "lock_attempt", "record_accepted", "record_failure",
           "record_lost_delivery", "release_dir", "running_attempts", "sample_rows", "slots_in_doubt", "spec_of",
           "start_release", "targets_of"]
