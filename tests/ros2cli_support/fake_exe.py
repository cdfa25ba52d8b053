#!/usr/bin/env python3
"""Executable installed into a throwaway ament prefix by the `ros2 run` tests.

Prints its arguments as one JSON line, then: `exit N` exits with N; `wait` prints `waiting` and
exits with 42 on SIGINT or 43 on SIGTERM (proving the signal reached it).
"""

import json
import signal
import sys
import time


def main() -> None:
    """Act as the arguments say."""
    args = sys.argv[1:]
    print(json.dumps(args), flush=True)
    if args[:1] == ['exit']:
        sys.exit(int(args[1]))
    if args[:1] == ['wait']:
        # The handler only notes the signal: printing from it raised "reentrant call inside
        # BufferedWriter" when the signal came while print('waiting') had not returned yet.
        received: list[int] = []
        signal.signal(signal.SIGINT, lambda signum, _frame: received.append(signum))
        signal.signal(signal.SIGTERM, lambda signum, _frame: received.append(signum))
        print('waiting', flush=True)
        deadline = time.monotonic() + 20.0
        while time.monotonic() < deadline and not received:
            time.sleep(0.05)
        if received:
            print(f'got {signal.Signals(received[0]).name}', flush=True)
            sys.exit(42 if received[0] == signal.SIGINT else 43)
        sys.exit(3)


if __name__ == '__main__':
    main()
