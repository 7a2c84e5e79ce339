"""Where two cycle recordings differ: metadata, attachments, and per channel the messages that differ
(for /joint_metrics the keys, for /events the lines).

    python scripts/91_mcap_diff.py OLD/cycle.mcap NEW/cycle.mcap
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict

from foxglove_schemas_protobuf.Log_pb2 import Log
from mcap.reader import make_reader


def load(path) -> tuple[dict, dict, dict]:
    """Messages (log time, bytes) per topic, metadata and attachments of a recording."""
    msgs = defaultdict(list)
    with open(path, "rb") as f:
        for _schema, channel, message in make_reader(f).iter_messages(log_time_order=True):
            msgs[channel.topic].append((message.log_time, message.data))
    with open(path, "rb") as f:
        meta = {m.name: dict(m.metadata) for m in make_reader(f).iter_metadata()}
    with open(path, "rb") as f:
        att = {a.name: a.data for a in make_reader(f).iter_attachments()}
    return msgs, meta, att


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("old")
    ap.add_argument("new")
    args = ap.parse_args(argv)
    a, ma, aa = load(args.old)
    b, mb, ab = load(args.new)
    print(f"metadata equal: {ma == mb}; attachments equal: {aa == ab}")
    differ = ma != mb or aa != ab
    for topic in sorted(set(a) | set(b)):
        diff = [i for i, (x, y) in enumerate(zip(a[topic], b[topic], strict=False)) if x != y]
        counts = (
            f" (counts {len(a[topic])} vs {len(b[topic])})"
            if len(a[topic]) != len(b[topic])
            else ""
        )
        print(f"  {topic:26s} {len(a[topic]):5d} messages, {len(diff):5d} differ{counts}")
        differ |= bool(diff or counts)
        if topic == "/joint_metrics" and diff:
            keys = set()
            for i in diff:
                x, y = json.loads(a[topic][i][1]), json.loads(b[topic][i][1])
                keys |= {k for k in x if x[k] != y.get(k)}
            print("     differing keys:", ", ".join(sorted(keys)))
        if topic == "/events":
            for i in diff:
                print("     old:", Log.FromString(a[topic][i][1]).message)
                print("     new:", Log.FromString(b[topic][i][1]).message)
    return 1 if differ else 0


if __name__ == "__main__":
    raise SystemExit(main())
