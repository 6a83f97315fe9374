"""What the Python check scripts share: one line per check, a free loopback port, and
the closing count with the exit status."""
import socket
import sys

results = []


def check(name, ok, detail):
    """Record a check and print its line."""
    results.append(ok)
    print(f"{'ok  ' if ok else 'FAIL'} {name}: {detail}", flush=True)


def free_port():
    """A free loopback TCP port."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def finish(label):
    """Print "LABEL: N passed, M failed" and exit 1 when a check failed."""
    passed = sum(results)
    print(f"{label}: {passed} passed, {len(results) - passed} failed")
    sys.exit(0 if passed == len(results) else 1)
