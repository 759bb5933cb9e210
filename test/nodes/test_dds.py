"""The suite's Fast DDS profile: installed, used unless the user chose one, fit for its waits."""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET

import pytest

from barrel_ros.nodes.controller_node import FAIL_SAFE_ACK
from barrel_ros.nodes.runtime.dds import PROFILES_ENV, suite_profile, use_suite_profile

NS = {'f': 'http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles'}


def test_a_profile_the_user_chose_is_left_alone(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(PROFILES_ENV, '/etc/rig/fastdds.xml')
    assert use_suite_profile() == '/etc/rig/fastdds.xml'
    assert os.environ[PROFILES_ENV] == '/etc/rig/fastdds.xml'


def test_without_a_choice_the_nodes_read_the_installed_suite_profile(
        monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv(PROFILES_ENV, raising=False)
    path = use_suite_profile()
    assert path == str(suite_profile())
    assert os.environ[PROFILES_ENV] == path


def test_reliable_writers_heartbeat_often_enough_for_the_suites_acknowledgement_waits() -> None:
    root = ET.parse(suite_profile()).getroot()
    writers = [w for w in root.findall('f:data_writer', NS) if w.get('is_default_profile')]
    assert len(writers) == 1
    period = writers[0].find('f:times/f:heartbeatPeriod', NS)
    assert period is not None
    seconds = int(period.findtext('f:sec', '0', NS)) + int(
        period.findtext('f:nanosec', '0', NS)) * 1e-9
    # a reader acknowledges in answer to a heartbeat: the fail-safe 0 V's wait and a node's
    # flush at shutdown must each span several
    assert 0.0 < seconds * 5 <= FAIL_SAFE_ACK
