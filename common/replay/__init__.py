"""The arranger's library: the replay ring and its targets, the sum tree of priorities, the
samples-per-insert limiter, exactly-once storage of segments and the arranger's durable store."""
