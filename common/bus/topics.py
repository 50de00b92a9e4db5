"""The run's topics: names of the key expressions under `zenzero/<run>/` (see DESIGN.md, "Processes and
topics"). Topics that must not lose data are declared with congestion control BLOCK (`Bus.publisher(...,
reliable=True)`); best-effort ones (metrics, limiter) keep zenoh's default DROP."""

SEGMENT = "segment"
SEGMENT_ACK = "segment-ack"
PRIORITIES = "priorities"
LIMITER = "limiter"
REANALYZE_JOB = "reanalyze/job"
REANALYZE_RESULT = "reanalyze/result"
WEIGHTS = "weights"
WEIGHTS_LATEST = "weights/latest"
BATCH = "batch"
METRICS = "metrics"
CONTROL = "control"
ALIVE = "alive"

# every service's metrics count the queries it sent per topic under this prefix (see Bus.get), so that a
# monitor, which cannot see request-reply traffic, can show its rate
QUERIES_SENT = "queries_sent/"
