"""A Python client of the Plunge coupling service (``plunge serve``; docs/service.md).

It speaks the service's wire contract directly with the Zenoh Python package
(``pip install "plunge-link[service]"``, eclipse-zenoh of the same version as the nodes):
``get`` on ``plunge/service/<name>/{submit, runs, run/<id>, cancel/<id>}`` with JSON bodies
and replies. A service started with a key (``plunge serve --new-key FILE``) is reached by
presenting it, as the Rust client does: Zenoh user ``plunge``, password
HMAC-SHA256(key, "plunge zenoh usrpwd v1") in hex (docs/protocol.md §7).

Example::

    from plunge_link.service import ServiceClient
    with ServiceClient("tcp/127.0.0.1:7450") as svc:
        run_id = svc.submit("launch/scenes/wet_dump.toml")["id"]
        final = svc.watch(run_id)            # prints a line whenever the run changes
        print(final["state"], final["out"])
"""
import hashlib
import hmac
import json
import time
from pathlib import Path

import zenoh

__all__ = ["ServiceClient", "ServiceError", "zenoh_password"]

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7450"
_FINAL = ("done", "failed", "cancelled")


class ServiceError(RuntimeError):
    """The service refused a request (its message), or none answered."""


def zenoh_password(key_hex):
    """The Zenoh password of a run or service key (64 hex digits)."""
    key = bytes.fromhex(key_hex.strip())
    if len(key) != 32:
        raise ValueError("a key is 64 hex digits")
    return hmac.new(key, b"plunge zenoh usrpwd v1", hashlib.sha256).hexdigest()


class ServiceClient:
    """A session connected to one service (see the module doc)."""

    def __init__(self, endpoint=DEFAULT_ENDPOINT, name="plunge", key_file=None, timeout=10.0):
        self.name, self.endpoint, self.timeout = name, endpoint, timeout
        conf = zenoh.Config()
        conf.insert_json5("mode", '"peer"')
        conf.insert_json5("scouting/multicast/enabled", "false")
        conf.insert_json5("connect/endpoints", json.dumps([endpoint]))
        if key_file is not None:
            pwd = zenoh_password(Path(key_file).read_text())
            conf.insert_json5("transport/auth/usrpwd/user", '"plunge"')
            conf.insert_json5("transport/auth/usrpwd/password", json.dumps(pwd))
        self._session = zenoh.open(conf)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self):
        self._session.close()

    def request(self, what, body=None):
        """The service's reply to ``what`` (a dict); ServiceError on an error reply or when
        no link opens or no service answers within ``timeout`` seconds."""
        key = f"plunge/service/{self.name}/{what}"
        payload = json.dumps(body).encode() if body is not None else b""
        deadline = time.monotonic() + self.timeout
        while not list(self._session.info.peers_zid()):
            if time.monotonic() > deadline:
                raise ServiceError(f"no link to {self.endpoint} within {self.timeout} s (is "
                                   "`plunge serve` running there? does it need a key file?)")
            time.sleep(0.02)
        while time.monotonic() < deadline:
            # A query no queryable matches ends at once without a reply: ask again.
            for reply in self._session.get(key, payload=payload, timeout=60.0):
                if reply.ok is None:
                    raise ServiceError(f"{key}: no answer: {reply.err.payload.to_string()}")
                answer = json.loads(reply.ok.payload.to_bytes())
                if answer.get("reply") == "error":
                    raise ServiceError(answer["message"])
                return answer
            time.sleep(0.05)
        raise ServiceError(f"no Plunge service `{self.name}` answered at {self.endpoint}")

    def submit(self, scene, external=None, wait=None, checkpoint_every=None, lease_ms=None):
        """Queue the scene file ``scene``; the reply: ``id``, ``warnings`` and, with
        ``external`` (``"dem"`` or ``"fluid"``), the ``endpoint`` and run ``key``."""
        scene = Path(scene)
        return self.request("submit", {
            "scene_name": scene.name,
            "scene_toml": scene.read_text(),
            "external": external,
            "wait": wait,
            "checkpoint_every": checkpoint_every,
            "lease_ms": lease_ms,
        })

    def runs(self):
        """Every run's record (its manifest.json), oldest first."""
        return self.request("runs")["runs"]

    def run(self, run_id):
        """One run's record and the last row of its DEM ledger as (column, value) pairs."""
        r = self.request(f"run/{run_id}")
        return r["run"], [tuple(c) for c in r["ledger"]]

    def cancel(self, run_id):
        """Cancel a run; its state when asked."""
        return self.request(f"cancel/{run_id}")["was"]

    def resume(self, run_id):
        """Queue a failed or cancelled run again from its last complete checkpoint; the
        coupling step it resumes at."""
        return self.request(f"resume/{run_id}")["step"]

    def watch(self, run_id, every=0.5, on_change=print):
        """Follow a run until it ends, calling ``on_change(record)`` whenever its state or
        step changes; the final record."""
        last = None
        while True:
            rec, _ = self.run(run_id)
            now = (rec["state"], rec["live"]["step"])
            if now != last and on_change is not None:
                on_change(rec)
            last = now
            if rec["state"] in _FINAL:
                return rec
            time.sleep(every)
