"""A Plunge protocol recording read by MCAP's own Python reader (mcap, mcap-protobuf-support),
the frames decoded from the schemas embedded in the file alone (no plunge.proto at hand).

usage: read_recording.py FILE.mcap
Fails unless: the three schemas are plunge.v0.Handshake, FieldFrame and Control; every
message decodes; each side has one handshake, frames for steps 0..N-1 in order and a STOP.
"""
import sys

from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory


def main(path):
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        names = sorted({s.name for s in reader.get_summary().schemas.values()})
        want = ["plunge.v0.Control", "plunge.v0.FieldFrame", "plunge.v0.Handshake"]
        assert names == want, f"schemas {names}, expected {want}"
        seen = {}
        for schema, channel, _message, proto in reader.iter_decoded_messages():
            _, run_id, role, topic = channel.topic.split("/")
            side = seen.setdefault(role, {"handshake": 0, "steps": [], "stop": 0})
            if topic == "handshake":
                assert proto.run_id == run_id, (proto.run_id, run_id)
                side["handshake"] += 1
            elif topic == "frame":
                assert len(proto.fields) > 0, f"{channel.topic}: a frame without fields"
                side["steps"].append(proto.step)
            elif topic == "control":
                side["stop"] += 1
    assert set(seen) == {"dem", "fluid"}, f"senders {sorted(seen)}"
    for role, side in seen.items():
        n = len(side["steps"])
        assert side["handshake"] == 1, f"{role}: {side['handshake']} handshakes"
        assert side["steps"] == list(range(n)) and n > 0, f"{role}: steps out of order"
        assert side["stop"] == 1, f"{role}: {side['stop']} control messages"
        print(f"{role}: 1 handshake, frames for steps 0..{n - 1}, 1 STOP")
    print(f"ok: {path} read by mcap's reader, every message decoded from its embedded schema")


if __name__ == "__main__":
    main(sys.argv[1])
