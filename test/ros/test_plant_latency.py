"""The running plant reports the delay of its commands on plant_status and /diagnostics: each command
reached the physics less than one physics period after it arrived."""

from __future__ import annotations

import pytest

from .test_plant_node import PLANT, Harness, start_plant

pytestmark = [pytest.mark.dds, pytest.mark.skipif(not PLANT.exists(), reason="run `make setup` first")]


@pytest.mark.parametrize("physics_rate_hz", [1000.0, 500.0])
def test_the_command_delay_is_reported_and_under_one_physics_period(physics_rate_hz):
    from diagnostic_msgs.msg import DiagnosticArray

    proc = start_plant(f"physics_rate_hz:={physics_rate_hz}")
    h = Harness()
    diags: list = []
    h.node.create_subscription(DiagnosticArray, "/diagnostics", diags.append, 10)
    try:
        assert h.spin_until(lambda: bool(h.status), 30.0), "no plant_status"
        assert h.status[-1].command_delay_p99_ms == 0.0  # no command yet
        n0 = len(h.status)
        assert h.spin_until(lambda: len(h.status) >= n0 + 3, 10.0, every=lambda: h.send([6.0, 6.0, 6.0]))
        timed = [s for s in h.status[n0 + 1:] if s.commands_accepted > 0]
        assert timed and all(0.0 <= s.command_delay_p50_ms <= s.command_delay_p99_ms < 1000.0 / physics_rate_hz
                             for s in timed)
        values = {kv.key: kv.value for kv in diags[-1].status[0].values}
        assert float(values["command_delay_p99_ms"]) < 1000.0 / physics_rate_hz
    finally:
        h.close()
        proc.terminate()
        proc.wait(timeout=15)
