"""The bus layer: how services talk over zenoh.

codec (msgpack with raw numpy arrays), messages (the versioned records and the data schema), topics (the
run's key expressions), session (zenoh sessions), runtime (what every service process shares), delivery
(exactly-once segments from collectors), weights (publishing and following versioned weights).
"""
