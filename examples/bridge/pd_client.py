"""A user's own controller on the twin over the bridge: a PD law on the knee, in Python.

Start the plant, then this client (two shells):

    hurex-mj serve nominal_sine --controller ff_pid
    python examples/bridge/pd_client.py            # or: --port P --kp 20 --kd 1

The policy gets each tick's sensor readings and reference sample (SI units, the twin's
convention: knee + = flexion) and answers the two valve duties in [-1, 1] (+ fills,
- exhausts). The C version of the same client is pd_client.c beside this file.
"""

from __future__ import annotations

import argparse
import math

from hurex_mj.bridge.client import BridgeClient, Tick


def pd_policy(kp: float, kd: float):
    """Flexor duty kp * e + kd * de (e = reference - knee, rad), the extensor's opposite."""
    errors: list[float] = []

    def policy(tick: Tick) -> tuple[float, float]:
        e = tick.reference.angle - tick.measurement.knee
        de = tick.reference.velocity - tick.measurement.knee_velocity
        errors.append(e)
        u = max(-1.0, min(1.0, kp * e + kd * de))
        return u, -u

    policy.errors = errors
    return policy


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--host", default="127.0.0.1")
    parser.add_argument("--port", type=int, default=47800)
    parser.add_argument("--kp", type=float, default=20.0, help="duty per rad of error")
    parser.add_argument("--kd", type=float, default=1.0, help="duty per rad/s of error")
    args = parser.parse_args()
    policy = pd_policy(args.kp, args.kd)
    with BridgeClient(args.host, args.port) as client:
        summary = client.run(policy)
    rmse = math.degrees(math.sqrt(sum(e * e for e in policy.errors) / max(1, len(policy.errors))))
    print(f"pd_client.py: {summary.ticks} ticks, ended {summary.reason}, RMSE {rmse:.3f} deg (measured knee)")


if __name__ == "__main__":
    main()
