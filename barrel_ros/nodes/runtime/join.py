"""The join of one sample's messages from several topics, by sample index."""

from __future__ import annotations


class SampleSlots:
    """The messages of one sample from several topics, joined by sample index.

    Messages of sample k (``header.frame_id``, parsed by :func:`contract.parse_index`) are
    collected in ``width`` slots until the node closes k; at most ``buffer`` incomplete samples
    are kept (the oldest is dropped first), so a lost message cannot grow the table.

    Indices are hostile input: a malformed ``frame_id`` (−1) is counted in :attr:`malformed`
    and dropped; a message of a sample already closed, up to ``buffer`` samples back, is a
    late duplicate and dropped (counted in :attr:`stale`); one more than ``buffer`` samples
    back is a *stream break* (a restarted writer, or a stray sample far ahead that was closed):
    the table accepts the samples from there on again (counted in :attr:`resets`), so a single
    sample far ahead can never make every later sample look old; when the table is full, the
    entry farthest from the message being stored is dropped (a stray far away, or a sample
    left incomplete long ago; never the live stream's next samples). A second message for a
    slot already filled is a conflict (two writers disagree about sample k): the first is kept,
    the sample is marked in :attr:`conflicted` (the node treats it as invalid) and counted in
    :attr:`conflicts`.

    Args:
        width: Slots per sample.
        buffer: Most incomplete samples kept, and how far back a sample is a late duplicate.
    """

    def __init__(self, width: int, buffer: int = 64) -> None:
        self.width = width
        self.buffer = buffer
        self.pending: dict[int, list[object]] = {}
        self.done = -1
        self.malformed = 0
        self.stale = 0
        self.resets = 0
        self.conflicts = 0
        self.conflicted: set[int] = set()

    def put(self, k: int, slot: int, value: object) -> list[object] | None:
        """Store ``value`` in ``slot`` of sample ``k``; its slots, or ``None`` if dropped."""
        if k < 0:
            self.malformed += 1
            return None
        if k <= self.done:
            if self.done - k <= self.buffer:
                self.stale += 1
                return None
            # a new stream (or the live one after a stray far ahead was closed): accept what
            # comes up to ``buffer`` samples behind this message too (a reference, published
            # ahead, may come before the estimates of the samples before it), and keep the
            # entries pending (the live stream's references published ahead are among them;
            # strays far away are the first evicted)
            self.done = k - 1 - self.buffer
            self.resets += 1
        entry = self.pending.get(k)
        if entry is None:
            if len(self.pending) >= self.buffer:
                # the entry farthest from this message goes (the older of two as far): what
                # arrives is the live stream almost always, so strays far ahead that never
                # complete, and samples left incomplete long ago (estimates from before the
                # first reference), go first; never the references published just ahead
                del self.pending[max(self.pending, key=lambda i: (abs(i - k), -i))]
            entry = self.pending[k] = [None] * self.width
        elif entry[slot] is not None:
            self.conflicts += 1
            self.conflicted.add(k)
            return None
        entry[slot] = value
        return entry

    def close(self, k: int) -> list[tuple[int, list[object]]]:
        """Sample ``k`` is handled: forget it and every older sample.

        A sample far ahead of the latest closed one (a stray) is forgotten alone: the live
        stream's entries stay, so it goes on when its next message arrives.

        Returns:
            The older incomplete samples forgotten with it, (index, slots) in index order
            (none for a stray), so the node can account for each.
        """
        if k - self.done > self.buffer and self.done >= 0:
            self.pending.pop(k, None)
            self.done = k
            return []
        self.done = k
        older = [i for i in self.pending if i <= k]
        forgotten = [(i, self.pending.pop(i)) for i in sorted(older) if i != k]
        self.pending.pop(k, None)
        if self.conflicted:
            self.conflicted = {i for i in self.conflicted if i > k}
        return forgotten

    def drain(self) -> list[tuple[int, list[object]]]:
        """Forget every incomplete sample; them, (index, slots) in index order."""
        forgotten = sorted(self.pending.items())
        self.pending.clear()
        return forgotten
