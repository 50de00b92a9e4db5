"""`zenzero monitor`: a live view of a run, from this machine or another, built from the bus alone.

It only listens. One subscriber on `zenzero/<run>/**` counts every message (key, size, time) and one
liveliness subscriber follows the members; both use zenoh RingChannels, which drop the oldest sample in
this process when it falls behind, so a slow or stopped monitor never makes the run's BLOCK publishers
wait. Decoding is limited to the small `metrics` and `limiter` messages, in the monitor's own loop.

Request-reply topics (`batch`, `weights/latest`, `reanalyze/job`) are invisible to a subscriber: their
rates come from counters in the services' metrics (queries sent, counted by `Bus.get`; replies served,
where the serving service counts them), so they are as fresh as the metrics interval.
"""

from zenzero.tools.monitor.cli import main

__all__ = ["main"]
