"""The arranger's log and snapshot, and its in-order, exactly-once acceptance of segments."""

import logging

import numpy as np
import pytest
from conftest import CARTPOLE

from zenzero.bus.messages import Segment
from zenzero.config import load_config
from zenzero.replay.arranger import Arranger
from zenzero.replay.store import ArrangerStore, StoreError
from zenzero.specs import DataSpec
from zenzero.testing.fakes import segment

SPEC = DataSpec.discrete((4,), 2)


def _segment(seq: int, t: int = 5, collector: str = "c", incarnation: int = 7) -> Segment:
    return segment(SPEC, t, seq=seq, collector=collector, incarnation=incarnation,
                   obs=np.full((t + 1, 4), seq, np.float32), actions=np.zeros(t, np.int64))


def _arranger(store, extra=()):
    config = load_config(CARTPOLE, ["arranger.min_size=5", *extra])
    return Arranger(SPEC, config, store, log=logging.getLogger("test"), rng=np.random.default_rng(0))


def test_a_record_cut_by_a_crash_is_dropped(tmp_path):
    store = ArrangerStore(tmp_path)
    store.load()
    for payload in (b"one", b"two", b"three"):
        store.append(payload)
    store.sync()
    store._log.write(b"\x10\x00\x00\x00par")  # a length of 16 and 3 bytes: the process died here
    store.close()
    again = ArrangerStore(tmp_path)
    assert again.load() == (None, [b"one", b"two", b"three"])
    again.append(b"four")
    again.sync()
    again.close()
    assert ArrangerStore(tmp_path).load()[1] == [b"one", b"two", b"three", b"four"]


def test_a_corrupt_snapshot_is_a_clear_error(tmp_path):
    (tmp_path / "snapshot.npz").write_bytes(b"not a zip")
    with pytest.raises(StoreError, match="snapshot.npz: not a readable arranger snapshot"):
        ArrangerStore(tmp_path).load()


def test_segments_are_accepted_in_order_once(tmp_path):
    arranger = _arranger(ArrangerStore(tmp_path))
    arranger.restore(SPEC)
    for seq in (0, 2, 1, 1, 0, 3):
        arranger.offer(_segment(seq), _segment(seq).to_bytes())
    assert [seq for _, seq, _, _ in arranger.pending] == [0, 1, 2, 3]
    assert arranger.counts["duplicates"] == 2
    arranger.store_pending()
    assert arranger.acks() == [("c", 7, 3)]
    assert arranger.replay.num_positions == 20
    # another incarnation of the same collector id starts again at 0
    arranger.offer(_segment(0, incarnation=8), _segment(0, incarnation=8).to_bytes())
    arranger.store_pending()
    assert arranger.acks() == [("c", 8, 0)]


def test_snapshot_plus_log_restore_everything(tmp_path):
    arranger = _arranger(ArrangerStore(tmp_path), ["arranger.replay_ratio=2"])
    arranger.restore(SPEC)
    for seq in range(3):
        arranger.offer(_segment(seq), _segment(seq).to_bytes())
    arranger.store_pending()
    arranger.acks()
    arranger.sample(4, "a")
    arranger.snapshot()
    for seq in range(3, 5):  # after the snapshot: only in the log
        arranger.offer(_segment(seq), _segment(seq).to_bytes())
    arranger.store_pending()
    arranger.acks()
    arranger.store.close()

    restored = _arranger(ArrangerStore(tmp_path), ["arranger.replay_ratio=2"])
    assert restored.restore(SPEC) == 2
    assert restored.replay.num_positions == 25
    assert (restored.limiter.inserts, restored.limiter.samples) == (25, 4)
    assert restored.sources[("c", 7)].stored == 4
    assert sorted(restored.acks()) == [("c", 7, 4)]
    restored.offer(_segment(4), _segment(4).to_bytes())  # a resend of a stored segment
    assert restored.counts["duplicates"] == 1 and not restored.pending
    batch = restored.sample(8, "a")
    assert set(np.unique(batch.obs)) <= {0.0, 1.0, 2.0, 3.0, 4.0}


def test_a_snapshot_of_another_config_is_refused(tmp_path):
    arranger = _arranger(ArrangerStore(tmp_path))
    arranger.restore(SPEC)
    arranger.offer(_segment(0), _segment(0).to_bytes())
    arranger.store_pending()
    arranger.snapshot()
    arranger.store.close()
    other = _arranger(ArrangerStore(tmp_path), ["arranger.capacity=500"])
    with pytest.raises(ValueError, match="does not fit this config"):
        other.restore(SPEC)


def test_inserts_stay_closed_while_a_segment_waits_for_the_limiter():
    """A collector that went on while a segment waits would collect env steps that the replay ratio does
    not let the learner train on: the limiter message keeps inserts closed until the queue is empty."""
    arranger = _arranger(None, ["arranger.replay_ratio=2", "arranger.min_size=5", "arranger.error_buffer=20",
                                "collector.segment_length=5", "learner.batch_size=4"])
    # band: min_size * 2 -/+ 20 = [-10, 30]; a segment of 5 adds 10
    for seq in range(4):
        arranger.offer(_segment(seq), b"")
    arranger.store_pending()
    assert arranger.replay.num_positions == 15 and len(arranger.pending) == 1  # 30 - 0 = 30: the 4th waits
    assert arranger.limiter.can_insert(1, arranger.replay.num_positions) is False
    arranger.sample(4, "a")                                # error 26: one position would fit, the segment not
    assert arranger.limiter.can_insert(1, arranger.replay.num_positions)
    assert arranger.limiter_fields()["insert_open"] is False
    arranger.sample(4, "a")                                # error 22 ... still not 5 positions
    arranger.sample(4, "a")                                # error 18: the segment fits
    arranger.store_pending()
    assert not arranger.pending and arranger.limiter_fields()["insert_open"] is True
