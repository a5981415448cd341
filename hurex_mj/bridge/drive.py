"""A shipped controller as the bridge's client: ``hurex-mj drive`` runs it against a ``hurex-mj serve`` server.

The controller is built from the scenario exactly as ``hurex-mj run`` builds it (its
nominal model and options), so in lockstep the served run is that run, bit for bit.
"""

from __future__ import annotations

from hurex_mj.bridge import wire
from hurex_mj.bridge.client import BridgeClient, Summary
from hurex_mj.bridge.settings import ClientSettings
from hurex_mj.core.fields import InputError
from hurex_mj.sim.scenario import Scenario, make_controller


def drive(scenario: Scenario, controller_name: str, host: str = ClientSettings.host, port: int = ClientSettings.port,
          timeout: float = ClientSettings.timeout) -> Summary:
    """Run `scenario`'s controller `controller_name` as the client of the server at `host`:`port`."""
    controller = make_controller(scenario, controller_name)
    with BridgeClient(host, port, timeout) as client:
        welcome = client.connect()
        if welcome.scenario != wire.decode_name(wire.encode_name(scenario.name)):
            raise InputError(f"the server runs scenario {welcome.scenario!r}, not {scenario.name!r}: the controller "
                             "is built on the scenario's nominal model; drive the scenario the server serves")
        if welcome.sample_time != controller.sample_time:
            raise InputError(f"the server ticks every {welcome.sample_time:g} s, controller {controller_name!r} "
                             f"every {controller.sample_time:g} s: serve with --controller {controller_name}")
        controller.reset()
        return client.run(lambda tick: controller.step(tick.time, tick.measurement, tick.reference))


__all__ = ["drive"]
