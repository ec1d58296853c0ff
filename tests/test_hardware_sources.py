"""Live teleoperation sources: keyboard jogging in the tool frame and a localhost UDP stream."""

import json
import socket

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from teachbot.hardware.interfaces import GripperState
from teachbot.hardware.sources import KEY_BINDINGS, JogSource, UdpSource


def test_jogging_moves_along_the_tool_axes_and_toggles_the_gripper(rig):
    arm, teleop = rig
    jog = JogSource(step=0.01)
    start = arm.pose()
    assert teleop.follow(jog)
    for _ in range(3):
        assert jog.press("w")  # forward: +X of the tool
    assert not jog.press("?")
    arm.advance(1.0)
    approach = Rotation.from_quat(start[3:]).apply([1, 0, 0])
    moved = np.subtract(arm.pose()[:3], start[:3])
    assert moved == pytest.approx(0.03 * approach, abs=1e-3)
    jog.press("g")
    arm.advance(0.2)
    assert arm.gripper == GripperState.CLOSED
    assert not teleop.stream_finished()  # a live source never ends
    teleop.stop_following()
    assert {"forward", "backward", "left", "right", "up", "down"} <= {v[0] for v in KEY_BINDINGS.values()}


def test_udp_stream_follows_valid_packets_and_counts_malformed_ones(rig):
    arm, teleop = rig
    source = UdpSource()
    try:
        assert source.address[0] == "127.0.0.1"
        sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        hand = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]
        sender.sendto(json.dumps({"pose": hand, "grip": 0}).encode(), source.address)
        assert teleop.follow(source)
        start = arm.pose()
        sender.sendto(b"not json", source.address)
        sender.sendto(json.dumps({"pose": [1, 2]}).encode(), source.address)
        sender.sendto(json.dumps({"pose": [0.0, 0.0, 0.05, 0, 0, 0, 1], "grip": 1}).encode(), source.address)
        arm.advance(1.0)
        sender.close()
        assert source.malformed == 2 and source.received == 2
        # the hand rose 5 cm along its own Z: the tool moves 5 cm along its own Z
        up = Rotation.from_quat(start[3:]).apply([0, 0, 1])
        assert np.subtract(arm.pose()[:3], start[:3]) == pytest.approx(0.05 * up, abs=1e-3)
        assert arm.gripper == GripperState.CLOSED
    finally:
        teleop.stop_following()
        source.close()
