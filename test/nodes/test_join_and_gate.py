"""The controller's join table and command gate against stray messages (fast; the node-level
tests are in ``test_stray_writers.py``)."""

from __future__ import annotations

import math

from barrel_ros.core.control.design import nominal_plant
from barrel_ros.core.control.law import ControlSample
from barrel_ros.core.control.presets import load_preset
from barrel_ros.core.control.safety import CommandGate, SampleLimits, StreamGuard
from barrel_ros.core.control.trajectory import Reference
from barrel_ros.core.rig.params import load_rig_parameters
from barrel_ros.nodes.runtime.join import SampleSlots

_REF, _EST = 0, 1




def test_far_ahead_messages_that_never_complete_do_not_evict_the_live_stream() -> None:
    """The controller's join table: 64 stray references far ahead, then the live stream.

    ``SampleSlots.put`` drops the *lowest* index when the table is full, so the strays (never
    completed, never closed) stay for good and every live reference is evicted before its
    estimate arrives: no sample finds its reference any more.
    """
    slots = SampleSlots(3, 64)
    published = -1
    joined = 0
    for k in range(2000):
        if published - k < 10:  # the trajectory: 20 ahead, refilled when < 10 remain
            for i in range(max(published + 1, k), k + 21):
                slots.put(i, _REF, 'ref')
            published = k + 20
        if k == 500:
            for i in range(64):
                slots.put(1_000_000 + i, _REF, 'stray')
        entry = slots.put(k, _EST, 'est')
        assert entry is not None
        if k > 600 and entry[_REF] is not None:
            joined += 1
        slots.close(k)
    assert joined == 2000 - 601, f'only {joined} of {2000 - 601} samples found their reference'


def test_a_finite_but_impossible_estimate_is_refused_or_leaves_the_law_finite() -> None:
    """One estimate ξ̂1 = 1e307 rad (finite) with a plausible measured sample, as the
    controller node applies the gate and the SMC: the gate lets it through (it checks only
    finiteness of ξ̂), the SMC returns u = NaN and keeps an integral of 2e304 rad·s, and every
    later sample is at −10 V."""
    rig = load_rig_parameters(None)
    law = load_preset('tuned', plant=nominal_plant(rig)).make_smc()
    gate = CommandGate(StreamGuard(25, 0.002, SampleLimits.for_rig(rig)), 5)
    ref = Reference(0.35, 0.0, 0.0, 0.0)
    us = []
    for k in range(40):
        xi1 = 1e307 if k == 10 else 0.35
        if gate.sample(k, k * 0.002, 0.35, 1e6, 4e6, xi1, 0.0, 0.0, 0.0):
            us.append(law.update(ref, ControlSample(xi1, 0.0, 0.0, 0.0, 0.35, 1e6, 4e6)).u)
        else:
            us.append(0.0)
    assert all(math.isfinite(u) for u in us), us
    assert math.isfinite(law.integral), law.integral
    assert abs(law.integral) < 1.0, law.integral
    assert sum(1 for u in us if abs(u) >= 10.0) <= 1, us


def test_a_stray_sample_far_ahead_that_completes_costs_the_live_stream_nothing() -> None:
    """A stray estimate far ahead is handled (and closed) between two live samples: the live
    references published ahead must survive it, and the live stream must go on."""
    slots = SampleSlots(3, 64)
    published = -1
    joined = 0
    for k in range(400):
        if published - k < 10:
            for i in range(max(published + 1, k), k + 21):
                slots.put(i, _REF, 'ref')
            published = k + 20
        if k == 200:
            assert slots.put(1_000_000, _EST, 'stray') is not None
            slots.close(1_000_000)
        entry = slots.put(k, _EST, 'est')
        assert entry is not None, f'live sample {k} dropped after the stray'
        joined += entry[_REF] is not None
        slots.close(k)
    assert joined == 400, f'only {joined} of 400 live samples found their reference'


def test_estimates_from_before_the_first_reference_do_not_starve_the_run() -> None:
    """HIL: the observer estimates the rig's stream for a second before the trajectory starts
    (the controller keeps them: their reference may still come); the trajectory's first burst
    (21 references) then arrives before the estimate of its first sample.

    Evicting the entry farthest from the latest *closed* sample (none yet) evicted each new
    entry in turn: the burst's references pushed each other out, no sample ever completed, and
    the controller never commanded (a 2.4 s HIL run, CI, 2026-12-15).
    """
    slots = SampleSlots(3, 64)
    for k in range(500):  # estimates, no reference yet: the run has not begun
        slots.put(k, _EST, 'est')
    published = 519
    for i in range(500, 521):  # the first burst, ahead of its estimates
        slots.put(i, _REF, 'ref')
    joined = 0
    for k in range(500, 1500):
        if published - k < 10:
            for i in range(published + 1, k + 21):
                slots.put(i, _REF, 'ref')
            published = k + 20
        entry = slots.put(k, _EST, 'est')
        assert entry is not None
        if entry[_REF] is not None:
            joined += 1
            slots.close(k)
    assert joined == 1000, f'only {joined} of 1000 samples found their reference'


def test_closing_a_sample_names_the_held_ones_it_forgets_but_not_for_a_stray_far_ahead() -> None:
    """The controller gives every sample it forgets on closing a later one its 0 V: the join
    table names them (those before the closed sample, in order), and none for a stray far
    ahead, which is forgotten alone while the live stream's samples stay."""
    slots = SampleSlots(3, 64)
    for k in (10, 11, 12, 14):
        slots.put(k, _EST, 'est')
    slots.put(15, _REF, 'ref')  # published ahead
    assert [i for i, _ in slots.close(12)] == [10, 11]
    slots.put(1_000_000, _EST, 'stray')
    assert slots.close(1_000_000) == []
    assert sorted(slots.pending) == [14, 15]
