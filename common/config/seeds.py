"""The seed of every random stream of a run, all derived from `run.seed` through one numpy `SeedSequence`.

Each service draws from its own child of `SeedSequence(run.seed)`, keyed by the service and, where several
of a kind run at once, by the process's id in the run: two collectors (or two reanalyzers) never share a
stream, the evaluator's episodes are never a collector's, and a service restarted under the same id draws
the same stream again (the evaluator's episodes stay the same across a resume, so its rounds compare
weights, not luck).
"""

from __future__ import annotations

import zlib

import numpy as np

# the first word of each stream's spawn key; the second is a hash of the process's id (0 for one of a kind)
STREAMS = {"learner": 0, "arranger": 1, "collector": 2, "evaluator": 3, "reanalyzer": 4,
           "offline_eval": 5}  # offline evaluations of a run's checkpoints (the benchmarks'): episodes of their own


def service_seed(run_seed: int, service: str, ident: str = "") -> int:
    """Returns the seed (an integer below 2**31) of `service`'s stream in a run of seed `run_seed`; `ident`
    (its id in the run) tells apart several processes of one kind."""
    if service not in STREAMS:
        raise ValueError(f"no random stream for service {service!r} (known: {', '.join(STREAMS)})")
    key = (STREAMS[service], zlib.crc32(ident.encode()) if ident else 0)
    return int(np.random.SeedSequence(run_seed, spawn_key=key).generate_state(1, np.uint32)[0] >> 1)
