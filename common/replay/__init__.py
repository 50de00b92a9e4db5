"""The arranger's library: the replay ring, the target maths over the arrays it gathers, the sum tree of
priorities, the samples-per-insert limiter, exactly-once storage of segments and the arranger's durable store."""
