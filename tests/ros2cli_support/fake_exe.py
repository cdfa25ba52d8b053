#!/usr/bin/env python3
"""Executable installed into a throwaway ament prefix by the `ros2 run` tests.

Prints its arguments as one JSON line, then: `exit N` exits with N; `wait` prints `waiting` and
exits with 42 on SIGINT or 43 on SIGTERM (proving the signal reached it).
"""

import json
import signal
import sys
import time


def _exit_on(signum: int, _frame: object) -> None:
    print(f'got {signal.Signals(signum).name}', flush=True)
    sys.exit(42 if signum == signal.SIGINT else 43)


def main() -> None:
    """Act as the arguments say."""
    args = sys.argv[1:]
    print(json.dumps(args), flush=True)
    if args[:1] == ['exit']:
        sys.exit(int(args[1]))
    if args[:1] == ['wait']:
        signal.signal(signal.SIGINT, _exit_on)
        signal.signal(signal.SIGTERM, _exit_on)
        print('waiting', flush=True)
        deadline = time.monotonic() + 20.0
        while time.monotonic() < deadline:
            time.sleep(0.05)
        sys.exit(3)


if __name__ == '__main__':
    main()
