"""The one protocol client (wakesteer.bus.protocol), in-process on LCM's memq:// provider: bad
messages counted per channel and dropped, replies matched, commands sent again on the monotonic
clock, the constants the tools name taken from the generated types."""
import gc
import os
import struct

import pytest

from wakesteer.bus import protocol
from wakesteer_msgs import channels, controller_status_t, farm_measurements_t, sim_control_t, sim_state_t, yaw_command_t

RUN_ID = 4242


def _state(run_id=RUN_ID, ack_seq=0, state=sim_state_t.STATE_READY) -> bytes:
    s = sim_state_t()
    s.header.run_id, s.ack_seq, s.state = run_id, ack_seq, state
    return s.encode()


def _handle_all(client):
    while client.lc.handle_timeout(0) > 0:
        pass


@pytest.fixture
def client():
    return protocol.ProtocolClient("memq://", RUN_ID, timeout_s=1.0, what="test")


def test_bad_messages_are_counted_per_channel_and_dropped(client):
    seen = []
    client.subscribe(channels.MEAS, farm_measurements_t, seen.append)
    real = farm_measurements_t()
    real.header.run_id = RUN_ID
    good = real.encode()
    foreign = good[:8] + struct.pack(">q", RUN_ID + 1) + good[16:]
    for data in (good[:30], good[:5], good + b"\0", b"\xff" + good[1:], _state(), b"random bytes, 16+", foreign, good):
        client.lc.publish(channels.MEAS, data)
    _handle_all(client)
    assert len(seen) == 1 and seen[0].header.run_id == RUN_ID
    assert client.bad.as_dict() == {channels.MEAS: {"malformed": 3, "wrong_fingerprint": 3, "foreign_run": 1}}
    assert client.bad.dropped() == 7


def test_the_generated_decoders_failure_is_counted_not_raised(client):
    """sim_state_t.decode raised struct.error on a truncated copy inside the old SIM_STATE handler."""
    with pytest.raises(struct.error):
        sim_state_t.decode(_state()[:36])
    client.lc.publish(channels.SIM_STATE, _state()[:36])
    _handle_all(client)
    assert client.bad.by_channel[channels.SIM_STATE]["malformed"] == 1


def test_replies_match_their_commands_and_a_lost_one_is_sent_again(client):
    sent = []
    client.lc.subscribe(channels.SIM_CTRL, lambda _c, d: sent.append(sim_control_t.decode(d)))
    q = client.control(0, sim_control_t.CMD_STEP, n_steps=3)
    client.lc.publish(channels.SIM_STATE, _state(ack_seq=q + 1))   # answers nothing awaited
    client.lc.publish(channels.SIM_STATE, _state(RUN_ID + 1, q))   # another run's
    with pytest.raises(TimeoutError):
        client.replies([q], retransmit_s=0.2)
    assert client.n_retransmits >= 3 and [c.header.seq for c in sent] == [q] * len(sent)
    assert {c.n_steps for c in sent} == {3} and len(client.extra_replies) == 1
    client.lc.publish(channels.SIM_STATE, _state(ack_seq=q))
    assert [r.ack_seq for r in client.replies([q])] == [q]
    assert client.bad.by_channel[channels.SIM_STATE]["foreign_run"] == 1


def test_sequence_numbers_and_episodes_are_the_clients(client):
    client.episodes[1] = 7
    a, b = client.header(1), client.header(0, episode=3, t_s=5.0)
    assert (a.seq, a.episode, a.run_id) == (0, 7, RUN_ID) and (b.seq, b.episode, b.t_s) == (1, 3, 5.0)
    assert client.control(0, sim_control_t.CMD_RESET) == 2


def test_constants_are_the_generated_types():
    assert protocol.flag_names(controller_status_t, "FALLBACK_") == {
        1: "inflow_stale", 2: "meas_stale", 4: "solver", 8: "greedy", 16: "turbine_fault", 32: "yaw_clipped",
        64: "rate_clipped"}
    assert protocol.flag_names(controller_status_t, "TFAULT_") == {
        1: "ws_stuck", 2: "ws_implausible", 4: "wd_bias", 8: "yaw_actuator", 16: "tripped", 32: "silent",
        64: "reported"}
    from wakesteer.reliability import fault_trials
    assert fault_trials.HOLD == yaw_command_t.MODE_HOLD == 4
    assert (fault_trials.INFLOW_STALE, fault_trials.MEAS_STALE) == (1, 2)


def test_a_port_it_cannot_listen_on_is_a_clear_error():
    """LCM that cannot bind (another socket holds the port without sharing it) is one RuntimeError
    naming the URL, not an AttributeError later; private URLs stay below the ephemeral ports."""
    import os
    import socket
    if "ttl=0" not in os.environ.get("LCM_DEFAULT_URL", ""):
        pytest.skip("needs the private LCM namespace of `tools/wakesteer test`")
    from wakesteer.bus import simbus
    holder = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    holder.bind(("0.0.0.0", 0))
    port = holder.getsockname()[1]
    try:
        with pytest.raises(RuntimeError, match=f"cannot listen on udpm://239.255.76.67:{port}"):
            protocol.ProtocolClient(f"udpm://239.255.76.67:{port}?ttl=0", 1, 5.0, "test")
    finally:
        holder.close()
    ports = {int(simbus.private_lcm_url().split(":")[2].split("?")[0]) for _ in range(200)}
    assert min(ports) >= 20000 and max(ports) < 32768


def test_unsubscribe_stops_delivery_and_keeps_the_lcm_subscription(client):
    """A handler removed gets nothing more, the channel is not decoded while it has none, and it
    can subscribe again — all on the one LCM subscription (LCM's own unsubscribe is never called)."""
    status = controller_status_t()
    status.header.run_id = RUN_ID
    lcm_subscriptions = []  # the objects themselves: held, so an id cannot be reused
    for cycle in range(3):
        seen = []
        handler = client.subscribe(channels.CTRL_STATUS, controller_status_t, seen.append)
        lcm_subscriptions.append(client._subs[channels.CTRL_STATUS][0])
        client.lc.publish(channels.CTRL_STATUS, status.encode())
        _handle_all(client)
        client.unsubscribe(channels.CTRL_STATUS, handler)
        client.lc.publish(channels.CTRL_STATUS, status.encode())
        client.lc.publish(channels.CTRL_STATUS, b"not decoded while nobody listens")
        _handle_all(client)
        assert len(seen) == 1, cycle
    assert all(sub is lcm_subscriptions[0] for sub in lcm_subscriptions)
    assert channels.CTRL_STATUS not in client.bad.by_channel  # the malformed ones were never checked


def test_close_lets_go_of_the_lcm_instance():
    """Without close() every client left its LCM's 6 descriptors open (its handlers refer back to
    it, a cycle lcm-python keeps from the collector); past 1024 LCM's select() overran its fd_set."""
    url = os.environ.get("LCM_DEFAULT_URL", "")
    if "ttl=0" not in url:
        pytest.skip("needs the private LCM URL of tools/wakesteer test")
    n_fds = lambda: len(os.listdir("/proc/self/fd"))  # noqa: E731
    before = n_fds()
    for _ in range(20):
        c = protocol.ProtocolClient(url, RUN_ID, what="test")
        c.subscribe(channels.CTRL_STATUS, controller_status_t, lambda _msg: None)
        c.close()
    gc.collect()
    assert n_fds() == before


def test_simbus_close_lets_go_of_the_lcm_instance_too():
    """SimBus (closed_loop's client) overrides close(); a benchmark of 250 runs leaked 6 descriptors
    a run through it until LCM's select() crashed the process."""
    from wakesteer.bus.simbus import SimBus
    url = os.environ.get("LCM_DEFAULT_URL", "")
    if "ttl=0" not in url:
        pytest.skip("needs the private LCM URL of tools/wakesteer test")
    before = len(os.listdir("/proc/self/fd"))
    for _ in range(20):
        SimBus(url, RUN_ID, 1.0, "test").close()
    gc.collect()
    assert len(os.listdir("/proc/self/fd")) == before
