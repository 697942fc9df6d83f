"""A DimRad stair-event consumer in Python: the example of the `dimrad`
package (pip install ./shared/dimrad-python).

Usage: python consumer.py [--prefix dimrad] [--iceoryx2-config config/iceoryx2.toml]
                          [--remote ENDPOINT [--leg-id LEG]]
                          [--count N] [--timeout-s S] [--json]

With --remote, the events of a leg on another machine, from its bridge at
the zenoh ENDPOINT (e.g. tcp/192.168.7.2:7447; the package's "remote" extra).

Prints one line per event; with --count, exits 0 once N events arrived and
1 if they did not within --timeout-s.
"""

import argparse
import dataclasses
import json
import sys
import time

from dimrad import RemoteStairEvents, StairEvents


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--prefix", default="dimrad")
    parser.add_argument("--iceoryx2-config", default="config/iceoryx2.toml")
    parser.add_argument("--count", type=int, default=0)
    parser.add_argument("--timeout-s", type=float, default=0.0)
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--remote", metavar="ENDPOINT")
    parser.add_argument("--leg-id", default="leg")
    args = parser.parse_args()
    if args.remote:
        events = RemoteStairEvents(endpoint=args.remote, leg_id=args.leg_id)
    else:
        events = StairEvents(args.prefix, args.iceoryx2_config, wait_s=args.timeout_s or 10.0)
    deadline = time.monotonic() + args.timeout_s if args.timeout_s else None
    received = 0
    while args.count == 0 or received < args.count:
        left_s = None if deadline is None else deadline - time.monotonic()
        event = events.receive(timeout_s=left_s)
        if event is None:
            print(f"only {received} of {args.count} events arrived", file=sys.stderr)
            return 1
        received += 1
        if args.json:
            print(json.dumps(dataclasses.asdict(event)), flush=True)
        else:
            fused = "—" if event.fused is None else f"{event.fused[0]:.1f} × {event.fused[1]:.1f} cm"
            print(f"frame {event.frame:>5} {event.status:<14} fused {fused}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
